// speechface: two pieces of work at once, one of them on a second thread.
#pragma once

#include <exception>
#include <thread>

namespace speechface {

// Runs `other` on a second thread while `here` runs on this one, and returns
// when both have finished. An exception from either is rethrown once both
// are done (here's first); nothing is left running.
template <class Other, class Here>
void alongside(Other &&other, Here &&here) {
  std::exception_ptr err;
  std::thread t([&] {
    try {
      other();
    } catch (...) {
      err = std::current_exception();
    }
  });
  try {
    here();
  } catch (...) {
    t.join();
    throw;
  }
  t.join();
  if (err) std::rethrow_exception(err);
}

}  // namespace speechface
