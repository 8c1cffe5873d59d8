// matgraph — python/cancel.cpp: long calls on a worker thread, with progress delivered on the caller's
// thread, cancel tokens and Ctrl-C polled every 20 ms. The worker never needs the GIL for any of this, so C++
// runs at full speed while Python stays responsive. A call with nothing to poll (no callback, no token, and
// not on the main thread, the only one Python delivers signals to) runs inline instead: a thread pool's task
// (a Dask worker's item) then costs no extra thread and no wake-ups that preempt the work of busy cores.
#include <chrono>
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>
#include <utility>

#include "python/bind.h"

namespace matgraph::pybind {
namespace {

struct Event {
    int done, total;
    std::string label;
};

class QueuedProgress final : public Progress {
public:
    void report(int done, int total, const std::string& label) override {
        std::lock_guard<std::mutex> lock(mutex_);
        if (events_.size() >= 4096) events_.pop_front();  // a slow callback sees the latest state
        events_.push_back({done, total, label});
    }
    std::deque<Event> take() {
        std::lock_guard<std::mutex> lock(mutex_);
        return std::exchange(events_, {});
    }

private:
    std::mutex mutex_;
    std::deque<Event> events_;
};

class IgnoredProgress final : public Progress {
  public:
    void report(int, int, const std::string&) override {}
};

bool on_main_thread() {
    const py::object main = py::module_::import("threading").attr("main_thread")();
    return py::cast<unsigned long>(main.attr("ident")) == PyThread_get_thread_ident();
}

}  // namespace

bool run_cancellable(const std::function<void(const std::atomic<bool>&, Progress&)>& work, const py::object& progress,
                     const py::object& cancel) {
    if (!cancel.is_none() && !py::hasattr(cancel, "is_set"))
        raise_type("cancel: expects an object with is_set() such as threading.Event, got " +
                   std::string(py::str(py::type::of(cancel).attr("__name__"))));
    if (!progress.is_none() && !PyCallable_Check(progress.ptr()))
        raise_type("progress: expects a callable (done, total, label)");
    std::atomic<bool> flag{false};
    QueuedProgress queue;
    std::exception_ptr worker_error, python_error;
    std::mutex mutex;
    std::condition_variable cv;
    bool finished = false;

    auto poll = [&] {  // GIL held
        if (python_error) return;
        try {
            for (auto& e : queue.take())
                if (!progress.is_none()) progress(e.done, e.total, e.label);
            if (!cancel.is_none() && py::bool_(cancel.attr("is_set")())) flag = true;
            if (PyErr_CheckSignals() != 0) throw py::error_already_set();
        } catch (...) {
            python_error = std::current_exception();
            flag = true;
        }
    };
    poll();  // a token set before the call cancels it before anything runs
    if (python_error) std::rethrow_exception(python_error);
    if (flag) return true;
    if (progress.is_none() && cancel.is_none() && !on_main_thread()) {
        IgnoredProgress ignored;
        py::gil_scoped_release release;
        work(flag, ignored);  // its exception propagates once the GIL is back
        return false;
    }
    {
        py::gil_scoped_release release;
        std::thread worker([&] {
            try {
                work(flag, queue);
            } catch (...) {
                worker_error = std::current_exception();
            }
            std::lock_guard<std::mutex> lock(mutex);
            finished = true;
            cv.notify_all();
        });
        for (bool done = false; !done;) {
            {
                std::unique_lock<std::mutex> lock(mutex);
                done = cv.wait_for(lock, std::chrono::milliseconds(20), [&] { return finished; });
            }
            py::gil_scoped_acquire gil;
            poll();
        }
        worker.join();
    }
    if (python_error) std::rethrow_exception(python_error);
    if (worker_error) std::rethrow_exception(worker_error);
    return flag.load();
}

}  // namespace matgraph::pybind
