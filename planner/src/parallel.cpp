#include "parallel.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace crdbrd::detail {
namespace {

thread_local bool inside_task = false;

class Pool {
 public:
  Pool() {
    const unsigned workers = std::max(1u, std::thread::hardware_concurrency()) - 1;
    for (unsigned i = 0; i < workers; ++i) threads_.emplace_back([this] { work(); });
  }
  ~Pool() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    wake_.notify_all();
    for (auto& t : threads_) t.join();
  }

  void run(std::size_t n, const std::function<void(std::size_t)>& f) {
    std::lock_guard<std::mutex> serial(run_mu_);  // one parallel_for at a time
    std::unique_lock<std::mutex> lock(mu_);
    job_ = &f;
    n_ = n;
    next_ = 0;
    error_ = nullptr;
    busy_ = threads_.size();
    ++generation_;
    lock.unlock();
    wake_.notify_all();
    drain();
    lock.lock();
    done_.wait(lock, [&] { return busy_ == 0; });
    job_ = nullptr;
    if (error_) std::rethrow_exception(error_);
  }
  bool has_workers() const { return !threads_.empty(); }

 private:
  void drain() {
    inside_task = true;
    for (std::size_t i; (i = next_.fetch_add(1)) < n_;) {
      try {
        (*job_)(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mu_);
        if (!error_) error_ = std::current_exception();
        // No task starts after the first failure: its error (a planning budget that ran out, a
        // bad input) ends the whole loop, and the others finish only what they are doing.
        next_.store(n_);
      }
    }
    inside_task = false;
  }
  void work() {
    std::uint64_t seen = 0;
    while (true) {
      std::unique_lock<std::mutex> lock(mu_);
      wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      lock.unlock();
      drain();
      lock.lock();
      if (--busy_ == 0) done_.notify_one();
    }
  }

  std::mutex mu_, error_mu_, run_mu_;
  std::condition_variable wake_, done_;
  const std::function<void(std::size_t)>* job_ = nullptr;
  std::size_t n_ = 0, busy_ = 0;
  std::atomic<std::size_t> next_{0};
  std::uint64_t generation_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
  std::vector<std::thread> threads_;
};

Pool& pool() {
  static Pool p;
  return p;
}

}  // namespace

void parallel_for(std::size_t n, const std::function<void(std::size_t)>& f) {
  if (n == 0) return;
  if (n == 1 || inside_task || !pool().has_workers()) {
    for (std::size_t i = 0; i < n; ++i) f(i);
    return;
  }
  pool().run(n, f);
}

}  // namespace crdbrd::detail
