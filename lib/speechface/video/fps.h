// speechface: a video's frame rate as the fraction the synthesiser and the
// timestamps take, in one place (training footage, speechface-eval's clips,
// speechface-resync).
#pragma once

namespace speechface {

// Integers (25/1), NTSC's x/1001 (29.97 -> 30000/1001), else millihertz
// (12.5 -> 12500/1000).
void fps_fraction(double fps, int &n, int &d);

}  // namespace speechface
