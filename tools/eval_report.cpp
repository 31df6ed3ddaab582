#include "eval_report.h"

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>

#include "json_out.h"
#include "speechface/error.h"

namespace eval_report {

using speechface::Error;

namespace {

std::string num(double v, int prec = 3) {
  if (std::isnan(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

// A figure's mean over the run's speakers.
ev::Mean mean_of(const Run &run, const std::function<double(size_t)> &get) {
  std::vector<std::pair<std::string, double>> v;
  for (size_t i = 0; i < run.clips.size(); ++i) v.emplace_back(run.clips[i].clip.speaker, get(i));
  return ev::speaker_mean(v);
}

// JSON numbers: NaN (undefined) is null; 4 decimals, as figures are read.
void add_num(JsonBuilder *b, double v) {
  if (std::isnan(v)) json_builder_add_null_value(b);
  else json_builder_add_double_value(b, std::round(v * 1e4) / 1e4);
}
void member_num(JsonBuilder *b, const char *k, double v) {
  json_builder_set_member_name(b, k);
  add_num(b, v);
}
void member_int(JsonBuilder *b, const char *k, long v) { jsonout::put(b, k, int64_t(v)); }
void member_text(JsonBuilder *b, const char *k, const std::string &v) { jsonout::put(b, k, v); }
void member_series(JsonBuilder *b, const char *k, const std::vector<double> &v) {
  json_builder_set_member_name(b, k);
  json_builder_begin_array(b);
  for (double x : v) add_num(b, x);
  json_builder_end_array(b);
}
void member_figures(JsonBuilder *b, const char *k, const ev::Figures *f) {
  json_builder_set_member_name(b, k);
  if (!f) { json_builder_add_null_value(b); return; }
  json_builder_begin_object(b);
  member_num(b, "r0", f->r0);
  member_num(b, "r0_hp", f->r0_hp);
  json_builder_set_member_name(b, "best_lag");
  if (f->correlated()) json_builder_add_int_value(b, f->lag);
  else json_builder_add_null_value(b);
  member_num(b, "best_lag_r", f->lag_r);
  member_num(b, "closed_in_silence", f->closed);
  member_num(b, "sd_ratio", f->sd_ratio);
  json_builder_end_object(b);
}

std::string svg_plot(const ClipResult &r, bool pixels) {
  const ev::Series &s = r.s;
  const int W = 900, H = 220, pad = 30;
  double hi = 0.05;
  for (auto *v : {&s.truth, &s.px, &s.lm})
    for (double x : *v) if (!std::isnan(x)) hi = std::max(hi, x);
  const size_t n = s.truth.size();
  auto path = [&](const std::vector<double> &v, double scale) {
    std::string d;
    bool pen = false;
    for (size_t i = 0; i < v.size(); ++i) {
      if (std::isnan(v[i])) { pen = false; continue; }
      const double x = pad + double(i) / std::max<size_t>(1, n - 1) * (W - 2 * pad);
      const double y = H - pad - v[i] * scale / hi * (H - 2 * pad);
      d += (pen ? "L" : "M") + num(x, 1) + "," + num(y, 1) + " ";
      pen = true;
    }
    return d;
  };
  std::string o = "<svg width='" + std::to_string(W) + "' height='" + std::to_string(H) +
                  "' style='background:#fff;border:1px solid #ccc'>";
  for (size_t i = 0; i < n; ++i)
    if (s.pause[i]) {
      const double x = pad + double(i) / std::max<size_t>(1, n - 1) * (W - 2 * pad);
      o += "<rect x='" + num(x, 1) + "' y='" + std::to_string(pad) + "' width='" +
           num(double(W - 2 * pad) / std::max<size_t>(1, n - 1), 1) + "' height='" + std::to_string(H - 2 * pad) +
           "' fill='#eee'/>";
    }
  double emax = 1e-9;
  for (double x : s.energy) emax = std::max(emax, x);
  o += "<path d='" + path(s.energy, hi / emax) + "' stroke='#bbb' fill='none'/>";
  o += "<path d='" + path(s.truth, 1) + "' stroke='#000' stroke-width='2' fill='none'/>";
  if (pixels) o += "<path d='" + path(s.px, 1) + "' stroke='#d33' stroke-width='1.5' fill='none'/>";
  o += "<path d='" + path(s.lm, 1) + "' stroke='#36c' stroke-dasharray='4,2' fill='none'/>";
  o += "<text x='" + std::to_string(pad) + "' y='18' font-size='12'>openness 0.." + num(hi, 2) + ", " +
       std::to_string(n) + " frames; grey bands: pauses</text></svg>";
  return o;
}

// HTML text: <, > and & escaped.
std::string html(const std::string &s) {
  std::string o;
  for (char c : s) o += c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : std::string(1, c);
  return o;
}

}  // namespace

std::vector<MeanRow> speaker_means(const Run &run) {
  const auto &c = run.clips;
  using F = std::function<double(size_t)>;
  std::vector<std::pair<std::string, F>> rows;
  if (run.pixels)
    rows.insert(rows.end(), {{"pixels r0", [&](size_t i) { return c[i].px.r0; }},
                             {"pixels r0_hp", [&](size_t i) { return c[i].px.r0_hp; }},
                             {"pixels closed-in-silence", [&](size_t i) { return c[i].px.closed; }},
                             {"pixels sd ratio", [&](size_t i) { return c[i].px.sd_ratio; }}});
  rows.insert(rows.end(), {{"landmarks r0", [&](size_t i) { return c[i].lm.r0; }},
                           {"landmarks r0_hp", [&](size_t i) { return c[i].lm.r0_hp; }},
                           {"landmarks closed-in-silence", [&](size_t i) { return c[i].lm.closed; }},
                           {"landmarks sd ratio", [&](size_t i) { return c[i].lm.sd_ratio; }},
                           {"energy peer r0", [&](size_t i) { return c[i].energy.r0; }},
                           {"energy peer r0_hp", [&](size_t i) { return c[i].energy.r0_hp; }},
                           {"true mouth closed-in-silence", [&](size_t i) { return c[i].truth_self.closed; }},
                           {"chance r0 (other clips' mouths)", [&](size_t i) { return run.chance.r0[i]; }},
                           {"chance r0_hp", [&](size_t i) { return run.chance.r0_hp[i]; }}});
  const bool px = run.pixels;
  auto syn = [&, px](size_t i) -> const ev::Figures & { return px ? c[i].px : c[i].lm; };
  rows.push_back({px ? "pixels r0 - energy r0" : "landmarks r0 - energy r0",
                  [&, syn](size_t i) { return syn(i).r0 - c[i].energy.r0; }});
  rows.push_back({px ? "pixels r0_hp - energy r0_hp" : "landmarks r0_hp - energy r0_hp",
                  [&, syn](size_t i) { return syn(i).r0_hp - c[i].energy.r0_hp; }});
  std::vector<MeanRow> out;
  for (const auto &[name, get] : rows) out.push_back({name, mean_of(run, get)});
  return out;
}

void print_clips(const Run &run) {
  const bool pixels = run.pixels;
  std::printf("model %s, %zu clips\n", run.model_path.c_str(), run.clips.size());
  std::printf("%-34s %-12s %5s %4s | %-27s | %-27s | %-13s | %s\n", "clip", "speaker", "frames", "pause",
              pixels ? "rendered pixels: r0 r0_hp lag closed sd" : "(no pixels)",
              "model landmarks: r0 r0_hp lag closed sd", "energy r0 r0_hp", "true closed");
  auto f5 = [](const ev::Figures &f) {
    char b[128];
    char lag[8] = " -";
    if (f.correlated()) std::snprintf(lag, sizeof lag, "%+d", f.lag);
    std::snprintf(b, sizeof b, "%6s %6s %2s %5s %5s", num(f.r0, 2).c_str(), num(f.r0_hp, 2).c_str(), lag,
                  num(f.closed, 2).c_str(), num(f.sd_ratio, 2).c_str());
    return std::string(b);
  };
  for (const ClipResult &r : run.clips) {
    std::printf("%-34s %-12s %5d %4d | %-27s | %-27s | %6s %6s | %5s\n",
                ev::base_name(r.clip.path).substr(0, 34).c_str(), r.clip.speaker.substr(0, 12).c_str(), r.frames,
                r.pauses, pixels ? f5(r.px).c_str() : "", f5(r.lm).c_str(), num(r.energy.r0, 2).c_str(),
                num(r.energy.r0_hp, 2).c_str(), num(r.truth_self.closed, 2).c_str());
    if (pixels) std::printf("  rendered against intended mouth: r %.2f at lag %+d\n", r.px_vs_lm.r, r.px_vs_lm.lag);
    if (r.shared >= 0) std::printf("  motion from any voice: the stage's share %.2f (0: the speaker's own mapping)\n", r.shared);
    for (const std::string &note : media::audio_timing_notes(r.timing)) std::printf("  note: %s\n", note.c_str());
    if (r.truth_found < r.frames * 9 / 10)
      std::printf("  warning: the true face was found in only %d of %d frames%s\n", r.truth_found, r.frames,
                  !r.lm.correlated() ? ": too few to correlate, the clip is left out of the r means" : "");
    if (pixels && r.px_found < r.frames * 9 / 10)
      std::printf("  warning: the tracker found the synthesised face in only %d of %d frames\n", r.px_found,
                  r.frames);
  }
}

void print_means(const Run &run, const std::vector<MeanRow> &means) {
  std::map<std::string, int> speakers;
  for (auto &r : run.clips) speakers[r.clip.speaker]++;
  std::printf("\nmeans over %zu speakers (each speaker's clips averaged first), +- bootstrap s.e. over speakers:\n",
              speakers.size());
  for (const MeanRow &row : means)
    std::printf("  %-34s %7s +- %s\n", row.name.c_str(), num(row.m.mean).c_str(), num(row.m.se).c_str());
}

void print_against(const Run &run, const std::vector<ClipResult> &other, const std::string &other_path) {
  std::printf("\n%s minus %s, paired by clip, means over speakers +- bootstrap s.e.\n"
              "(a difference within about two s.e. of zero is noise):\n",
              other_path.c_str(), run.model_path.c_str());
  struct Diff { const char *name; double ev::Figures::*f; bool px; };
  const std::vector<Diff> diffs = {{"pixels r0", &ev::Figures::r0, true}, {"pixels r0_hp", &ev::Figures::r0_hp, true},
                                   {"pixels closed-in-silence", &ev::Figures::closed, true},
                                   {"pixels sd ratio", &ev::Figures::sd_ratio, true},
                                   {"landmarks r0", &ev::Figures::r0, false},
                                   {"landmarks r0_hp", &ev::Figures::r0_hp, false},
                                   {"landmarks closed-in-silence", &ev::Figures::closed, false},
                                   {"landmarks sd ratio", &ev::Figures::sd_ratio, false}};
  for (const Diff &d : diffs) {
    if (d.px && !run.pixels) continue;
    auto fig = [&](const ClipResult &r) { return d.px ? r.px.*d.f : r.lm.*d.f; };
    const ev::Mean m = mean_of(run, [&](size_t i) { return fig(other[i]) - fig(run.clips[i]); });
    const ev::Mean b = mean_of(run, [&](size_t i) { return fig(other[i]); });
    std::printf("  %-30s B %6s  B - model %+7.3f +- %s\n", d.name, num(b.mean).c_str(), m.mean, num(m.se).c_str());
  }
}

void write_json(const Run &run, const std::vector<MeanRow> &means, const std::string &out) {
  jsonout::Ref<JsonBuilder> jb(json_builder_new());
  JsonBuilder *b = jb.p;
  json_builder_begin_object(b);
  member_text(b, "model", run.model_path);
  member_text(b, "options", run.options);
  member_int(b, "reads", run.pixels ? run.reads : 0);
  member_int(b, "fits", run.fits);
  member_num(b, "closed_below", run.closed_below);
  json_builder_set_member_name(b, "clips");
  json_builder_begin_array(b);
  for (size_t i = 0; i < run.clips.size(); ++i) {
    const ClipResult &r = run.clips[i];
    json_builder_begin_object(b);
    member_text(b, "clip", r.clip.path);
    member_text(b, "speaker", r.clip.speaker);
    member_int(b, "frames", r.frames);
    member_int(b, "pause_frames", r.pauses);
    member_num(b, "speech_start_s", r.timing.start_s);
    member_int(b, "audio_gaps", r.timing.gaps);
    member_num(b, "audio_gap_s", r.timing.gap_s);
    json_builder_set_member_name(b, "audio_gaps_filled");
    json_builder_add_boolean_value(b, r.timing.gaps_filled);
    member_figures(b, "pixels", run.pixels ? &r.px : nullptr);
    member_figures(b, "landmarks", &r.lm);
    member_figures(b, "energy", &r.energy);
    member_num(b, "true_closed_in_silence", r.truth_self.closed);
    if (r.shared >= 0) member_num(b, "stage_share", r.shared);  // motion from any voice; absent without a stage
    member_num(b, "chance_r0", run.chance.r0[i]);
    member_num(b, "chance_r0_hp", run.chance.r0_hp[i]);
    json_builder_set_member_name(b, "series");
    json_builder_begin_object(b);
    member_num(b, "fps", r.s.fps);
    member_series(b, "truth", r.s.truth);
    if (run.pixels) member_series(b, "pixels", r.s.px);
    if (!r.s.px_reads.empty()) {
      json_builder_set_member_name(b, "pixel_reads");
      json_builder_begin_array(b);
      for (const auto &read : r.s.px_reads) {
        json_builder_begin_array(b);
        for (double x : read) add_num(b, x);
        json_builder_end_array(b);
      }
      json_builder_end_array(b);
    }
    member_series(b, "landmarks", r.s.lm);
    member_series(b, "energy", r.s.energy);
    member_series(b, "pause", std::vector<double>(r.s.pause.begin(), r.s.pause.end()));
    json_builder_end_object(b);
    json_builder_end_object(b);
  }
  json_builder_end_array(b);
  json_builder_set_member_name(b, "speaker_means");
  json_builder_begin_object(b);
  for (const MeanRow &row : means) {
    json_builder_set_member_name(b, row.name.c_str());
    json_builder_begin_object(b);
    member_num(b, "mean", row.m.mean);
    member_num(b, "se", row.m.se);
    member_int(b, "speakers", row.m.n);
    json_builder_end_object(b);
  }
  json_builder_end_object(b);
  json_builder_end_object(b);
  const std::string j = jsonout::text(b, true) + "\n";
  if (out == "-") {
    std::fputs(j.c_str(), stdout);
    return;
  }
  std::ofstream f(out);
  if (!(f << j)) throw Error(out + ": cannot write");
}

void write_html(const Run &run, const std::string &dir) {
  ::mkdir(dir.c_str(), 0755);
  std::string h = "<!doctype html><meta charset='utf-8'><title>speechface-eval</title>"
                  "<style>body{font-family:sans-serif;margin:2em}td,th{padding:2px 8px;text-align:right}"
                  "</style><h1>speechface-eval</h1><p>model <code>" + html(run.model_path) + "</code>, options <code>" +
                  html(run.options) + "</code></p><p><b>black</b>: the true mouth; <b style='color:#d33'>red"
                  "</b>: the synthesised mouth found on the rendered frames; <b style='color:#36c'>blue, "
                  "dashed</b>: the model's own landmarks; grey: the band-passed audio energy (the naive "
                  "peer), scaled; grey bands: pauses from the audio.</p>";
  for (const ClipResult &r : run.clips)
    h += "<h3>" + html(ev::base_name(r.clip.path)) + " (" + html(r.clip.speaker) + ")</h3><p>pixels r0 " +
         num(r.px.r0, 2) + ", r0_hp " + num(r.px.r0_hp, 2) + "; landmarks r0 " + num(r.lm.r0, 2) + ", r0_hp " +
         num(r.lm.r0_hp, 2) + "; energy r0 " + num(r.energy.r0, 2) + ", r0_hp " + num(r.energy.r0_hp, 2) +
         "</p>" + svg_plot(r, run.pixels);
  std::ofstream f(dir + "/index.html");
  if (!(f << h)) throw Error(dir + "/index.html: cannot write");
  std::printf("report: %s/index.html\n", dir.c_str());
}

}  // namespace eval_report
