// speechface tests: a minimal check framework (no dependency beyond the
// standard library). CHECK records a failure and goes on; each test file's
// main returns non-zero when any check failed and prints
// "N passed, M failed".
#pragma once

#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

namespace check {

// Real-time checks (frames paced by the clock, queues that do not grow, no
// late frames) mean nothing in a -Dsanitize=true build, which runs several
// times slower: there the tests check what was produced, not how fast. The
// ordinary build, the one CI runs, checks both.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kTimingChecks = false;
#else
constexpr bool kTimingChecks = true;
#endif

inline int &passed() { static int n = 0; return n; }
inline int &failed() { static int n = 0; return n; }
inline std::vector<std::pair<std::string, std::function<void()>>> &tests() {
  static std::vector<std::pair<std::string, std::function<void()>>> t;
  return t;
}
struct Register {
  Register(const char *name, std::function<void()> f) { tests().emplace_back(name, std::move(f)); }
};
// CHECK_ONLY=name,name runs only the tests named (e.g. under valgrind).
inline bool selected(const std::string &name) {
  const char *only = std::getenv("CHECK_ONLY");
  if (!only || !*only) return true;
  const std::string list = std::string(",") + only + ",";
  return list.find("," + name + ",") != std::string::npos;
}
inline int run_all() {
  int ran = 0;
  for (auto &t : tests()) {
    if (!selected(t.first)) continue;
    ++ran;
    const int before = failed();
    try {
      t.second();
    } catch (const std::exception &e) {
      std::printf("  exception: %s\n", e.what());
      ++failed();
    }
    std::printf("%s %s\n", failed() == before ? "ok  " : "FAIL", t.first.c_str());
  }
  if (ran == 0) {
    std::printf("CHECK_ONLY selects no test\n");
    return 1;
  }
  std::printf("%d passed, %d failed\n", passed(), failed());
  return failed() ? 1 : 0;
}

}  // namespace check

#define TEST(name) \
  static void name(); \
  static check::Register reg_##name(#name, name); \
  static void name()

#define CHECK(cond) \
  do { \
    if (cond) ++check::passed(); \
    else { ++check::failed(); std::printf("  %s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, #cond); } \
  } while (0)

#define CHECK_NEAR(a, b, tol) \
  do { \
    const double va_ = (a), vb_ = (b); \
    if (std::abs(va_ - vb_) <= (tol)) ++check::passed(); \
    else { ++check::failed(); std::printf("  %s:%d: %s = %.9g, %s = %.9g, differ by more than %g\n", __FILE__, __LINE__, #a, va_, #b, vb_, double(tol)); } \
  } while (0)

#define CHECK_THROWS_WITH(expr, text) \
  do { \
    bool thrown_ = false; \
    std::string msg_; \
    try { expr; } catch (const std::exception &e_) { thrown_ = true; msg_ = e_.what(); } \
    if (thrown_ && msg_.find(text) != std::string::npos) ++check::passed(); \
    else { ++check::failed(); std::printf("  %s:%d: %s did not throw an error containing '%s' (got '%s')\n", __FILE__, __LINE__, #expr, text, msg_.c_str()); } \
  } while (0)

#define TEST_MAIN int main() { return check::run_all(); }
