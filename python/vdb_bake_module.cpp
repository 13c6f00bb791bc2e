// The Python module `vdb_bake` (pybind11): scenes from files or numpy arrays, bakes, caches,
// queries and renders, each a call of a pipeline job (src/vdb_bake/pipeline/). This file only
// converts arguments and results and runs the jobs so that Python stays responsive: a long job
// (bake, cache load, render) runs on a worker thread with the GIL released while the calling
// thread waits in slices of kPollSeconds, taking the GIL back to deliver progress and warnings
// to Python and to run PyErr_CheckSignals(); a Ctrl-C (KeyboardInterrupt) or an exception of
// the progress callable fires the job's Interrupter, so the job stops at its next check and
// leaves no file (util/interrupt.h, AtomicOutput).
//
// Errors: vdb_bake.Error (a RuntimeError) carries the library's one-line message, the one the
// CLI prints after "vdb_bake: error: " with options named as the keywords are (util/error.h);
// vdb_bake.InputError (bad files) and
// vdb_bake.UsageError (bad arguments; also a ValueError) derive from it.
//
// Units as in the library: positions in world units, irradiance W/m^2, radiance W/(sr m^2),
// point-light power W, spot intensity W/sr, directional irradiance W/m^2.
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <climits>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <csignal>
#include <deque>
#include <exception>
#include <functional>
#include <initializer_list>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "vdb_bake/baseline/photon_map.h"
#include "vdb_bake/cache/backend.h"
#include "vdb_bake/cache/display_grids.h"
#include "vdb_bake/pipeline/export_job.h"
#include "vdb_bake/inspect/json_text.h"
#include "vdb_bake/vdbio/metadata_keys.h"
#include "vdb_bake/pipeline/bake_job.h"
#include "vdb_bake/pipeline/load_bake_job.h"
#include "vdb_bake/pipeline/query_job.h"
#include "vdb_bake/pipeline/render_job.h"
#include "vdb_bake/pipeline/save_bake_job.h"
#include "vdb_bake/pipeline/scene_job.h"
#include "vdb_bake/pipeline/stats_json.h"
#include "vdb_bake/scene/material_ranges.h"
#include "vdb_bake/scene/scene_arrays.h"
#include "vdb_bake/util/constants.h"
#include "vdb_bake/util/memory_budget.h"
#include "vdb_bake/util/random.h"
#include "vdb_bake/vdbio/photon_map_io.h"
#include "vdb_bake/version.h"

namespace py = pybind11;
using namespace vdb_bake;

namespace {

constexpr double kPollSeconds = 0.05;

PyObject* gError = nullptr;
PyObject* gInputError = nullptr;
PyObject* gUsageError = nullptr;

// ---- running a job ---------------------------------------------------------------------------

/// Collects what a job reports (any thread) until the calling thread hands it to Python, and
/// holds the job's commit of its files until everything reported before it has been handed
/// on (JobObserver::beforeCommit): a progress callable that raises on the last report still
/// interrupts the job before a file is in place.
class QueuedObserver : public JobObserver {
public:
    struct Event {
        enum Kind { Begin, Progress, End, Warning } kind;
        std::string text;
        uint64_t done = 0, total = 0;
    };
    void warning(const std::string& line) override { push({Event::Warning, line}); }
    void beginProgress(const std::string& label, uint64_t total) override {
        std::lock_guard<std::mutex> lock(mMutex);
        mLabel = label;
        mTotal = total;
        mEvents.push_back({Event::Begin, label, 0, total});
    }
    void progress(uint64_t done) override {
        std::lock_guard<std::mutex> lock(mMutex);
        // Only the latest count of a stage matters: replace a queued one.
        if (!mEvents.empty() && mEvents.back().kind == Event::Progress)
            mEvents.back().done = done;
        else
            mEvents.push_back({Event::Progress, mLabel, done, mTotal});
    }
    void endProgress(bool completed) override {
        std::lock_guard<std::mutex> lock(mMutex);
        mEvents.push_back({Event::End, mLabel, completed ? mTotal : 0, mTotal});
    }
    void beforeCommit() override {
        std::unique_lock<std::mutex> lock(mMutex);
        mCommitWaiting = true;
        mWake.notify_all();
        mWake.wait(lock, [&] { return mAbandoned || (mEvents.empty() && !mDelivering); });
        mCommitWaiting = false;
    }

    // The calling thread's side.
    /// Waits up to @p seconds, less when the job ends or waits to commit; true once it ended.
    bool wait(double seconds) {
        std::unique_lock<std::mutex> lock(mMutex);
        mWake.wait_for(lock, std::chrono::duration<double>(seconds),
                       [&] { return mFinished || (mCommitWaiting && !mEvents.empty()); });
        return mFinished;
    }
    /// The queued events, to hand on; delivered() when they are.
    std::deque<Event> take() {
        std::lock_guard<std::mutex> lock(mMutex);
        mDelivering = true;
        std::deque<Event> out;
        out.swap(mEvents);
        return out;
    }
    void delivered() { set(mDelivering, false); }
    /// Python raised: no more events are handed on (the job is being interrupted).
    void abandon() { set(mAbandoned, true); }
    /// The job's thread: the job returned or threw.
    void finish() { set(mFinished, true); }

private:
    void push(Event e) {
        std::lock_guard<std::mutex> lock(mMutex);
        mEvents.push_back(std::move(e));
    }
    void set(bool& flag, bool value) {
        std::lock_guard<std::mutex> lock(mMutex);
        flag = value;
        mWake.notify_all();
    }
    std::mutex mMutex;
    std::condition_variable mWake;
    std::deque<Event> mEvents;
    std::string mLabel;
    uint64_t mTotal = 0;
    bool mCommitWaiting = false, mDelivering = false, mAbandoned = false, mFinished = false;
};

/// Python text of library bytes: messages, names and metadata are UTF-8 when well formed, but a
/// Latin-1 file name or a corrupt file's metadata is not, and must not make the text empty (or
/// raise UnicodeDecodeError). Such a string is read as Latin-1, as `vdb_bake inspect --json`
/// and the stats JSON read it (inspect/json_text.h): lossless, and most likely what it is.
py::str text(const std::string& bytes) {
    const std::string s = asUtf8(bytes);
    PyObject* o = PyUnicode_DecodeUTF8(s.data(), py::ssize_t(s.size()), "replace");
    if (!o) throw py::error_already_set();
    return py::reinterpret_steal<py::str>(o);
}

/// A file name as Python spells file names (os.fsdecode: invalid bytes as surrogates), so the
/// text opens the same file again.
py::str pathText(const std::string& s) {
    PyObject* o = PyUnicode_DecodeFSDefaultAndSize(s.data(), py::ssize_t(s.size()));
    if (!o) throw py::error_already_set();
    return py::reinterpret_steal<py::str>(o);
}

/// Hands queued events to Python (GIL held). Returns false when Python raised (the error is
/// left set).
bool deliver(QueuedObserver& observer, const py::object& progress) {
    for (const auto& e : observer.take()) {
        if (e.kind == QueuedObserver::Event::Warning) {
            if (PyErr_WarnEx(PyExc_UserWarning, std::string(text(e.text)).c_str(), 1) != 0) return false;
            continue;
        }
        if (progress.is_none()) continue;
        // progress(stage, done, total): total 0 = a stage that cannot count its work; done ==
        // total at its end.
        try {
            const py::str stage = text(e.text);
            if (e.kind == QueuedObserver::Event::Begin) progress(stage, 0, e.total);
            else if (e.kind == QueuedObserver::Event::Progress) progress(stage, e.done, e.total);
            else if (e.done == e.total) progress(stage, e.total, e.total);
        } catch (py::error_already_set& err) {
            err.restore();
            return false;
        }
    }
    return true;
}

/// Runs job(context) on a worker thread (see the top of the file) and returns its result; a
/// Python exception raised meanwhile (KeyboardInterrupt, an error of @p progress) interrupts
/// the job and is re-raised once it has stopped. Until then @p unblock (if any) is called every
/// poll on the calling thread: for a stage that waits in a system call no interrupt reaches
/// (a FIFO's open(2), Scene.load). Call with the GIL held.
template <typename Job>
auto runJob(int threads, uint64_t memoryLimit, const py::object& progress, Job&& job,
            const std::function<void()>& unblock = {}) -> decltype(job(JobContext{})) {
    using Result = decltype(job(JobContext{}));
    Interrupter interrupter;
    QueuedObserver observer;
    JobContext context;
    context.observer = &observer;
    context.interrupter = &interrupter;
    context.threads = threads;
    context.memoryLimit = memoryLimit;
    context.commandLine = "python: import vdb_bake";

    std::optional<Result> result;
    std::exception_ptr failure;
    PyObject *type = nullptr, *value = nullptr, *trace = nullptr;  // the Python error, if any
    {
        py::gil_scoped_release release;
        std::thread worker([&] {
            try {
                result.emplace(job(context));
            } catch (...) {
                failure = std::current_exception();
            }
            observer.finish();
        });
        for (;;) {
            const bool stop = observer.wait(kPollSeconds);
            {
                py::gil_scoped_acquire acquire;
                if (!type) {
                    // The interrupter fires before delivered() lets a waiting commit go on.
                    if (!deliver(observer, progress) || PyErr_CheckSignals() != 0) {
                        PyErr_Fetch(&type, &value, &trace);
                        interrupter.interrupt(SIGINT);
                        observer.abandon();
                    }
                    observer.delivered();
                }
            }
            if (stop) break;
            if (type && unblock) unblock();
        }
        worker.join();
    }
    if (type) {
        PyErr_Restore(type, value, trace);
        throw py::error_already_set();
    }
    if (failure) std::rethrow_exception(failure);
    const bool ok = deliver(observer, progress);
    observer.delivered();
    if (!ok) throw py::error_already_set();
    return std::move(*result);
}

// ---- arguments -------------------------------------------------------------------------------

std::string typeName(const py::handle& h) { return std::string(py::str(py::type::handle_of(h).attr("__name__"))); }

/// A dict key or keyword as text for a message: its UTF-8, or its repr when it has none (a str
/// with a lone surrogate, which std::string(py::str) would raise UnicodeEncodeError for).
std::string keyText(const py::handle& key) {
    if (PyUnicode_Check(key.ptr())) {
        if (const char* u = PyUnicode_AsUTF8(key.ptr())) return u;
        PyErr_Clear();
    }
    return std::string(py::str(py::repr(key)));
}

/// A file path argument: str, bytes or os.PathLike (as os.fsencode takes them, so a name that is
/// not UTF-8 works too), not empty: the CLI refuses an empty value, and an empty output would
/// write nothing without a word.
std::string pathArg(const py::handle& h, const std::string& what) {
    if (!py::isinstance<py::str>(h) && !py::isinstance<py::bytes>(h) &&
        !py::hasattr(h, "__fspath__"))
        throw UsageError(what + ": must be a path (str, bytes or os.PathLike), got " + typeName(h));
    std::string path;
    try {
        path = py::module_::import("os").attr("fsencode")(h).cast<py::bytes>();
    } catch (py::error_already_set& e) {
        // os.fsencode raises UnicodeEncodeError for a lone surrogate it cannot escape
        // ('\ud800'; '\udcff' is the byte 0xff) and TypeError for an __fspath__ that returns
        // no str or bytes.
        if (e.matches(PyExc_UnicodeError))
            throw UsageError(what + ": not valid text (it holds a lone surrogate)");
        throw UsageError(what + ": must be a path (str, bytes or os.PathLike), got " + typeName(h) +
                         " whose __fspath__() gives no str or bytes");
    }
    if (path.empty()) throw UsageError(what + ": must not be empty (a file path)");
    // The library's paths are C strings: one with a NUL named another file (Scene.load said
    // "a"; bake(output='a\0.vdb') wrote 'a').
    if (path.find('\0') != std::string::npos) throw UsageError(what + ": contains a NUL byte");
    return path;
}

/// A str argument (pybind11's own cast error names neither the argument nor the type).
std::string strArg(const py::handle& h, const std::string& what) {
    if (!py::isinstance<py::str>(h)) throw UsageError(what + ": must be a str, got " + typeName(h));
    Py_ssize_t size = 0;
    const char* utf8 = PyUnicode_AsUTF8AndSize(h.ptr(), &size);
    if (!utf8) {  // a lone surrogate (os.fsdecode of a name that is not UTF-8) has no UTF-8
        PyErr_Clear();
        throw UsageError(what + ": not valid text (it holds a lone surrogate)");
    }
    return std::string(utf8, size_t(size));
}

/// True or False, Python's or numpy's (numpy.bool_, numpy.bool in numpy 2): neither is a number
/// here, although numpy's has __index__ (so photons=numpy.bool_(True) was 1 photon).
bool isTruthValue(const py::handle& h) {
    if (py::isinstance<py::bool_>(h)) return true;
    const std::string type = Py_TYPE(h.ptr())->tp_name;
    return type == "numpy.bool_" || type == "numpy.bool";
}

/// The whole number @p h stands for (its __index__), or a UsageError: not for a bool, a float, a
/// str, or an object whose __index__ fails (a numpy array of one element: it is no scalar).
py::object wholeNumber(const py::handle& h, const std::string& what) {
    if (isTruthValue(h) || !py::hasattr(h, "__index__"))
        throw UsageError(what + ": must be a whole number (int), got " + typeName(h));
    py::object index = py::reinterpret_steal<py::object>(PyNumber_Index(h.ptr()));
    if (!index) {
        PyErr_Clear();
        throw UsageError(what + ": must be a whole number (int), got " + typeName(h));
    }
    return index;
}

/// A real number argument (int, float or anything with __float__, not a str or bool).
double numberArg(const py::handle& h, const std::string& what) {
    if (py::isinstance<py::str>(h) || py::isinstance<py::bytes>(h) || isTruthValue(h) ||
        !(py::hasattr(h, "__float__") || py::hasattr(h, "__index__")))
        throw UsageError(what + ": must be a number, got " + typeName(h));
    const double v = PyFloat_AsDouble(h.ptr());
    if (v == -1.0 && PyErr_Occurred()) {
        const bool overflow = PyErr_ExceptionMatches(PyExc_OverflowError);
        PyErr_Clear();
        if (overflow) throw UsageError(what + ": out of range (beyond a double)");
        throw UsageError(what + ": must be a number, got " + typeName(h));
    }
    return v;
}

/// A whole-number argument (an int or anything with __index__, not a float, str or bool).
int intArg(const py::handle& h, const std::string& what) {
    const long long v = PyLong_AsLongLong(wholeNumber(h, what).ptr());
    if (PyErr_Occurred() || v < INT_MIN || v > INT_MAX) {
        PyErr_Clear();
        throw UsageError(what + ": out of range");
    }
    return int(v);
}

/// The photon count of bake(): an int, or a float that is a whole number (1e6), as the CLI's
/// --photons takes "1e6"; the range and its messages are the pipeline's photonCount.
uint64_t photonsArg(const py::handle& h) {
    const bool text = py::isinstance<py::str>(h) || py::isinstance<py::bytes>(h);
    if (!text && !isTruthValue(h) && !py::hasattr(h, "__len__")) {  // no str, bool or array
        if (py::hasattr(h, "__index__")) {
            const py::object index = py::reinterpret_steal<py::object>(PyNumber_Index(h.ptr()));
            if (index) {
                const double v = PyLong_AsDouble(index.ptr());
                if (v != -1.0 || !PyErr_Occurred()) return photonCount(v);
                PyErr_Clear();  // beyond a double: far beyond 2^40 either way
                const bool positive = PyObject_RichCompareBool(index.ptr(), py::int_(0).ptr(), Py_GT) == 1;
                return photonCount(positive ? 1e300 : -1.0);
            }
            PyErr_Clear();
        } else if (py::hasattr(h, "__float__")) {
            const double v = PyFloat_AsDouble(h.ptr());
            if (v != -1.0 || !PyErr_Occurred()) return photonCount(v);
            PyErr_Clear();
        }
    }
    throw UsageError("photons: must be a whole number, got " + typeName(h));
}

/// A whole number in [0, 2^64) (the seed, as the CLI's --seed takes it).
/// The CLI's texts for --seed (flags.cpp), with the argument's name.
uint64_t unsignedArg(const py::handle& h, const std::string& what) {
    const py::object index = wholeNumber(h, what);
    if (PyObject_RichCompareBool(index.ptr(), py::int_(0).ptr(), Py_LT) == 1)
        throw UsageError(what + ": must be a whole number >= 0");
    const unsigned long long v = PyLong_AsUnsignedLongLong(index.ptr());
    if (PyErr_Occurred()) {
        PyErr_Clear();
        throw UsageError(what + ": '" + std::string(py::str(index)) + "' is out of range");
    }
    return uint64_t(v);
}

/// Scene.from_arrays' meters_per_unit: the JSON scene's range and text, a bad argument (it was
/// an InputError "meters_per_unit 0 is out of range [1e-06, 1e+06]").
double metersPerUnitArg(const py::handle& h) {
    const double v = numberArg(h, "meters_per_unit");
    if (!(v >= kMinMetersPerUnit && v <= kMaxMetersPerUnit))
        throw UsageError(std::string("meters_per_unit: ") + kMetersPerUnitRange);
    return v;
}

/// A choice among names (mode, filter, grid_style): a str, not empty (the CLI's "must not be
/// empty" for any flag; the parsers said "unknown mode ''").
std::string choiceArg(const py::handle& h, const std::string& what) {
    std::string text = strArg(h, what);
    if (text.empty()) throw UsageError(what + ": must not be empty");
    return text;
}

/// True or False (or numpy.bool_): an int, None or a str is a mistake, not a truth value.
bool boolArg(const py::handle& h, const std::string& what) {
    if (py::isinstance<py::bool_>(h)) return h.cast<bool>();
    if (isTruthValue(h)) return PyObject_IsTrue(h.ptr()) == 1;
    throw UsageError(what + ": must be True or False, got " + typeName(h));
}

/// None (no limit) or the most memory the job may use, as the CLI's --memory-limit takes it: a str
/// such as "512M", "4G" or "1.5G", or an int of bytes. 0 = no limit.
uint64_t memoryLimitArg(const py::handle& h) {
    if (h.is_none()) return 0;
    if (py::isinstance<py::str>(h)) {
        const std::string text = strArg(h, "memory_limit");
        if (text.empty()) throw UsageError("memory_limit: must not be empty");  // as any CLI flag's
        return parseByteSize(text, "memory_limit");
    }
    if (isTruthValue(h) || !py::hasattr(h, "__index__"))
        throw UsageError("memory_limit: must be None, a size such as '4G' or a whole number of bytes, got " +
                         typeName(h));
    return parseByteSize(std::string(py::str(wholeNumber(h, "memory_limit"))), "memory_limit");
}

/// None or progress(stage, done, total): checked before the job starts, not at its first report.
py::object progressArg(const py::object& h) {
    if (!h.is_none() && !PyCallable_Check(h.ptr()))
        throw UsageError("progress: must be None or callable as progress(stage, done, total), got " + typeName(h));
    return h;
}

/// A list (or other iterable) of dicts; a str, bytes, a dict or None is refused by name.
py::iterable listArg(const py::handle& h, const std::string& what) {
    if (py::isinstance<py::str>(h) || py::isinstance<py::bytes>(h) || py::isinstance<py::dict>(h) ||
        !py::isinstance<py::iterable>(h))
        throw UsageError(what + ": must be a list of dicts, got " + typeName(h));
    return py::reinterpret_borrow<py::iterable>(h);
}

/// A number argument in @p range when one is given, checked as given, before the rounding to
/// float (scene/material_ranges.h, the rule the JSON scenes apply), as float.
float rangedArg(const py::handle& h, const std::string& what, const ValueRange* range) {
    const double d = numberArg(h, what);
    if (range && !range->admits(d))
        throw UsageError(what + ": must be " + range->text + ", got " + std::string(py::repr(h)));
    return float(d);
}

/// Three numbers, each in @p range when one is given (rangedArg).
glm::vec3 vec3(const py::handle& h, const std::string& what, const ValueRange* range = nullptr) {
    if (py::isinstance<py::str>(h) || py::isinstance<py::bytes>(h) || !py::isinstance<py::iterable>(h))
        throw UsageError(what + ": must be 3 numbers, got " + typeName(h));
    std::vector<float> v;
    for (const py::handle& x : py::reinterpret_borrow<py::iterable>(h)) {
        if (v.size() == 3) throw UsageError(what + ": must be 3 numbers, got more");
        v.push_back(rangedArg(x, what + "[" + std::to_string(v.size()) + "]", range));
    }
    if (v.size() != 3) throw UsageError(what + ": must be 3 numbers, got " + std::to_string(v.size()));
    return {v[0], v[1], v[2]};
}

/// One number (a grey colour) or three, each in @p range when one is given.
glm::vec3 colourArg(const py::handle& h, const std::string& what, const ValueRange* range = nullptr) {
    if (py::isinstance<py::str>(h) || py::isinstance<py::bytes>(h) || py::isinstance<py::iterable>(h))
        return vec3(h, what, range);
    return glm::vec3(rangedArg(h, what, range));
}

/// Reads the keys of @p d, refusing unknown ones (an unknown option is an error, STYLE.md).
class Keys {
public:
    Keys(const py::handle& h, std::string what) : mWhat(std::move(what)) {
        if (!py::isinstance<py::dict>(h)) throw UsageError(mWhat + ": must be a dict");
        mDict = h.cast<py::dict>();
    }
    bool has(const char* key) {
        mUsed.push_back(key);
        return mDict.contains(key);
    }
    py::object get(const char* key) { return mDict[key]; }
    std::string str(const char* key) { return strArg(get(key), mWhat + "." + key); }
    float number(const char* key) { return float(numberArg(get(key), mWhat + "." + key)); }
    /// A number in @p range, checked before it is rounded to float.
    float number(const char* key, const ValueRange& range) {
        return rangedArg(get(key), mWhat + "." + key, &range);
    }
    glm::vec3 vec(const char* key, glm::vec3 fallback, const ValueRange* range = nullptr) {
        return has(key) ? vec3(get(key), mWhat + "." + key, range) : fallback;
    }
    /// A colour or an amount per channel: one number (grey) or three, as a JSON scene takes it.
    glm::vec3 colour(const char* key, glm::vec3 fallback, const ValueRange* range = nullptr) {
        return has(key) ? colourArg(get(key), mWhat + "." + key, range) : fallback;
    }
    /// Refuses the dict unless it has every key of @p keys (a JSON scene's rule and message:
    /// "point_lights[0]: needs 'position' and 'power'"); called after the keys given were read,
    /// so a key of a wrong type is named first.
    void require(std::initializer_list<const char*> keys) const {
        bool all = true;
        for (const char* k : keys) all = all && mDict.contains(k);
        if (all) return;
        std::string list;
        size_t n = 0;
        for (const char* k : keys) {
            ++n;
            list += std::string(n == 1 ? "" : n == keys.size() ? " and " : ", ") + "'" + k + "'";
        }
        throw UsageError(mWhat + ": needs " + list);
    }
    const std::string& what() const { return mWhat; }
    void finish() const {
        for (auto item : mDict) {
            const std::string k = keyText(item.first);
            if (std::find(mUsed.begin(), mUsed.end(), k) == mUsed.end()) {
                std::string known;
                for (const auto& u : mUsed) known += (known.empty() ? "" : ", ") + u;
                throw UsageError(mWhat + ": unknown key '" + k + "' (known: " + known + ")");
            }
        }
    }

private:
    std::string mWhat;
    py::dict mDict;
    std::vector<std::string> mUsed;
};

/// A point or spot light's radius and soft falloff, as a JSON scene's (docs/SCENE_FORMAT.md).
template <typename LightT>
void lightRadius(Keys& k, LightT& l) {
    static constexpr ValueRange kRadius{0, kMaxWorldCoordinate, "in [0, 1e11] world units"};
    if (k.has("radius")) l.radius = k.number("radius", kRadius);
    if (k.has("soft_falloff")) l.softFalloff = boolArg(k.get("soft_falloff"), k.what() + ".soft_falloff");
}

/// A C-contiguous (N, @p columns) array of @p T, or UsageError naming @p what (no copy is made,
/// so the caller's array is read or written in place).
template <typename T>
py::array checkedArray(const py::handle& h, const std::string& what, py::ssize_t columns,
                       const char* dtypeName) {
    if (!py::isinstance<py::array>(h))
        throw UsageError(what + ": must be a numpy array " +
                         (columns ? "(N, " + std::to_string(columns) + ")" : std::string("(N,)")) + " of " + dtypeName);
    py::array a = py::reinterpret_borrow<py::array>(h);
    const bool shapeOk = columns == 0 ? a.ndim() == 1 : (a.ndim() == 2 && a.shape(1) == columns);
    if (!a.dtype().is(py::dtype::of<T>()) || !shapeOk || !(a.flags() & py::array::c_style)) {
        std::string shape;
        for (py::ssize_t i = 0; i < a.ndim(); ++i) shape += (i ? ", " : "") + std::to_string(a.shape(i));
        throw UsageError(what + ": must be a C-contiguous " +
                         (columns ? "(N, " + std::to_string(columns) + ")" : std::string("(N,)")) + " " +
                         dtypeName + " array, got " + std::string(py::str(a.dtype())) + " (" + shape + ")" +
                         (a.flags() & py::array::c_style ? "" : " not C-contiguous") +
                         " (convert with numpy.ascontiguousarray(a, dtype=numpy." + dtypeName + "))");
    }
    return a;
}

// ---- the classes -----------------------------------------------------------------------------

using ScenePtr = std::shared_ptr<const Scene>;

/// A bake in memory and the scene it lights (the renderer needs both).
struct PyCache {
    ScenePtr scene;
    BakeJobResult bake;
};

ScenePtr sceneFromPython(py::object vertices, py::object triangles, py::object materialIndices,
                         py::object materials, py::object pointLights, py::object spotLights,
                         py::object directionalLights, py::object environment, py::object cameras,
                         double metersPerUnit, const std::string& name, py::object areaLights) {
    SceneArrays a;
    a.name = name;
    const py::array v = checkedArray<float>(vertices, "vertices", 3, "float32");
    const py::array t = checkedArray<uint32_t>(triangles, "triangles", 3, "uint32");
    a.vertices = static_cast<const float*>(v.data());
    a.vertexCount = size_t(v.shape(0));
    a.triangles = static_cast<const uint32_t*>(t.data());
    a.triangleCount = size_t(t.shape(0));
    py::array m;
    if (!materialIndices.is_none()) {
        m = checkedArray<uint32_t>(materialIndices, "material_indices", 0, "uint32");
        if (size_t(m.shape(0)) != a.triangleCount)
            throw UsageError("material_indices: " + std::to_string(m.shape(0)) + " rows for " +
                             std::to_string(a.triangleCount) + " triangles");
        a.materialIndices = static_cast<const uint32_t*>(m.data());
    }
    if (materials.is_none()) {
        a.materials.emplace_back("default");
    } else {
        size_t i = 0;
        for (const py::handle& h : listArg(materials, "materials")) {
            Keys k(h, "materials[" + std::to_string(i++) + "]");
            Material mat(k.has("name") ? k.str("name") : "material" + std::to_string(i - 1));
            // In the ranges a JSON scene's materials have (scene/material_ranges.h), checked as given.
            mat.albedo = k.colour("albedo", mat.albedo, &kAlbedoRange);
            mat.emission = k.colour("emission", mat.emission, &kEmissionRange);
            for (const MaterialParameter& p : kMaterialParameters)
                if (k.has(p.key)) mat.*p.field = k.number(p.key, p.range);
            k.finish();
            a.materials.push_back(mat);
        }
    }
    size_t i = 0;
    for (const py::handle& h : listArg(pointLights, "point_lights")) {
        Keys k(h, "point_lights[" + std::to_string(i++) + "]");
        PointLight l;
        if (k.has("name")) l.name = k.str("name");
        l.position = k.vec("position", l.position);
        l.power = k.colour("power", l.power, &kPowerRange);
        lightRadius(k, l);
        k.require({"position", "power"});
        k.finish();
        a.pointLights.push_back(l);
    }
    i = 0;
    for (const py::handle& h : listArg(spotLights, "spot_lights")) {
        Keys k(h, "spot_lights[" + std::to_string(i++) + "]");
        SpotLight l;
        if (k.has("name")) l.name = k.str("name");
        l.position = k.vec("position", l.position);
        l.direction = k.vec("direction", l.direction);
        l.intensity = k.colour("intensity", l.intensity, &kIntensityRange);
        // A JSON scene's cone angles are in [0, 90] degrees, checked in double; here the same
        // range in radians, checked as given (before the rounding to float, which took
        // 90.0000001 degrees as pi/2).
        static constexpr ValueRange kConeAngle{0, 0.5 * kPi, "in [0, pi/2] radians"};
        if (k.has("inner_angle")) l.innerAngle = k.number("inner_angle", kConeAngle);
        if (k.has("outer_angle")) l.outerAngle = k.number("outer_angle", kConeAngle);
        // Blender's spot blend: Blender's (Cycles') smoothstep edge instead of glTF's curve.
        if (k.has("blend")) {
            static constexpr ValueRange kBlend{0, 1, "in [0, 1] (Blender's spot blend)"};
            if (k.has("inner_angle"))
                throw UsageError(k.what() + ": give inner_angle (glTF's edge) or blend (Blender's), not both");
            l.curve = SpotCurve::Blender;
            l.blend = k.number("blend", kBlend);
            l.innerAngle = float((1.0 - double(l.blend)) * double(l.outerAngle));  // as a JSON scene
        }
        lightRadius(k, l);
        k.require({"position", "direction", "intensity"});
        k.finish();
        a.spotLights.push_back(l);
    }
    i = 0;
    for (const py::handle& h : listArg(directionalLights, "directional_lights")) {
        Keys k(h, "directional_lights[" + std::to_string(i++) + "]");
        DirectionalLight l;
        if (k.has("name")) l.name = k.str("name");
        l.direction = k.vec("direction", l.direction);
        l.irradiance = k.colour("irradiance", l.irradiance, &kIrradianceRange);
        static constexpr ValueRange kSunAngle{0, kPi, "in [0, pi] radians (the sun's angular diameter)"};
        if (k.has("angle")) l.angle = k.number("angle", kSunAngle);
        k.require({"direction", "irradiance"});
        k.finish();
        a.directionalLights.push_back(l);
    }
    i = 0;
    for (const py::handle& h : listArg(areaLights, "area_lights")) {
        // As a JSON scene's area_lights (docs/SCENE_FORMAT.md): Blender's shapes, square by default.
        Keys k(h, "area_lights[" + std::to_string(i++) + "]");
        AreaLight l;
        if (k.has("name")) l.name = k.str("name");
        l.position = k.vec("position", l.position);
        l.direction = k.vec("direction", l.direction);
        const std::string shape = k.has("shape") ? k.str("shape") : "square";
        const bool twoSizes = shape == "rectangle" || shape == "ellipse";
        const std::string article = shape == "ellipse" ? "an " : "a ";
        if (!twoSizes && shape != "square" && shape != "disk")
            throw UsageError(k.what() + ".shape: must be 'square', 'rectangle', 'disk' or 'ellipse' (got '" +
                             shape + "')");
        l.shape = shape == "disk" || shape == "ellipse" ? AreaShape::Ellipse : AreaShape::Rectangle;
        static constexpr ValueRange kSize{0, kMaxWorldCoordinate, "in (0, 1e11] world units"};
        auto size = [&](const char* key) {
            const float v = k.number(key, kSize);
            if (!(v > 0.f)) throw UsageError(k.what() + "." + key + ": must be in (0, 1e11] world units");
            return v;
        };
        if (k.has("size")) l.sizeX = l.sizeY = size("size");
        if (twoSizes) {
            if (!k.has("size_y")) throw UsageError(k.what() + ": " + article + shape + " needs 'size_y'");
            l.sizeY = size("size_y");
        } else if (k.has("size_y")) {
            throw UsageError(k.what() + ".size_y: " + article + shape +
                             " has one size ('size'); size_y is for a rectangle or an ellipse");
        }
        if (k.has("x_axis")) {
            l.xAxis = k.vec("x_axis", l.xAxis);
        } else if (shape != "disk") {
            throw UsageError(k.what() + ": " + article + shape +
                             " needs 'x_axis' (the direction of its local X, perpendicular to 'direction')");
        } else {
            glm::vec3 t, b;
            const float len = glm::length(l.direction);
            if (len > 0.f && std::isfinite(len)) orthonormalBasis(l.direction / len, t, b);
            l.xAxis = t;  // a zero direction is refused by the scene's limits
        }
        l.power = k.colour("power", l.power, &kPowerRange);
        k.require({"position", "direction", "size", "power"});
        k.finish();
        a.areaLights.push_back(l);
    }
    if (!environment.is_none()) a.environment.radiance = colourArg(environment, "environment", &kRadianceRange);
    i = 0;
    for (const py::handle& h : listArg(cameras, "cameras")) {
        Keys k(h, "cameras[" + std::to_string(i) + "]");
        Camera c;
        if (k.has("name")) c.name = k.str("name");
        c.eye = k.vec("eye", c.eye);
        c.target = k.vec("target", c.target);
        c.up = k.vec("up", c.up);
        if (k.has("fov")) c.fovDegrees = k.number("fov");
        k.require({"name", "eye", "target"});
        k.finish();
        for (const Camera& o : a.cameras)
            if (o.name == c.name)
                throw UsageError("cameras[" + std::to_string(i) + "]: duplicate camera name '" + c.name + "'");
        a.cameras.push_back(c);
        ++i;
    }
    a.metersPerUnit = metersPerUnit;
    py::gil_scoped_release release;
    return std::make_shared<const Scene>(sceneFromArrays(a));
}

py::dict cacheInfo(const PyCache& c) {
    py::dict d;
    d[metaKey::kCacheBackend] = cacheBackendName(c.bake.backend);
    if (c.bake.cache) {
        const CacheInfo& i = c.bake.cache->info;
        d[metaKey::kVoxelSize] = i.voxelSize;
        d[metaKey::kResolution] = i.resolution;
        d[metaKey::kSceneFile] = text(i.sceneFile);
        d[metaKey::kSceneHash] = i.sceneHash;
        d[metaKey::kMetersPerUnit] = i.metersPerUnit;
        d[metaKey::kVersion] = text(i.version);
        d[metaKey::kPhotons] = i.photons;
        d[metaKey::kRadius] = i.radius;
        d[metaKey::kSeed] = i.seed;
        d[metaKey::kMaxDepth] = i.maxDepth;
        d[metaKey::kMipLevels] = c.bake.cache->mipLevelCount();
        d["voxels"] = c.bake.cache->voxelCount();
        d["clusters"] = c.bake.cache->clusters().size();
    } else {
        const BakeJobStats& s = c.bake.stats;
        d[metaKey::kSceneFile] = text(s.scene);
        d[metaKey::kPhotons] = s.photonsEmitted;
        d[metaKey::kSeed] = s.seed;
        d[metaKey::kMaxDepth] = s.maxDepth;
        d[metaKey::kKnn] = s.knn;
        d[metaKey::kStoredPoints] = s.photonsStored;
    }
    d[metaKey::kIrradianceUnits] = "W/m^2";
    return d;
}

CameraSelection cameraSelection(const py::object& camera) {
    CameraSelection s;
    if (camera.is_none()) return s;
    if (py::isinstance<py::str>(camera)) {
        s.name = strArg(camera, "camera");
        // The library's empty name is "not given" (the first camera): '' is a mistake.
        if (s.name.empty()) throw UsageError("camera: must not be empty (a camera name, or None for the scene's first)");
        return s;
    }
    if (!py::isinstance<py::dict>(camera))
        throw UsageError("camera: must be None, a camera name (str) or a dict, got " + typeName(camera));
    Keys k(camera, "camera");
    if (k.has("eye")) s.eye = vec3(k.get("eye"), "camera.eye");
    if (k.has("target")) s.target = vec3(k.get("target"), "camera.target");
    if (k.has("up")) s.up = vec3(k.get("up"), "camera.up");
    if (k.has("fov")) s.fovDegrees = numberArg(k.get("fov"), "camera.fov");
    k.finish();
    if (!s.eye || !s.target) throw UsageError("camera: a dict needs both 'eye' and 'target'");
    return s;
}

/// A Scene argument (None refused by the caller's message).
std::shared_ptr<Scene> sceneArg(const py::handle& h, const std::string& what, bool noneOk) {
    if (h.is_none()) {
        if (noneOk) return nullptr;
        throw UsageError(what + ": a Scene is needed");
    }
    if (!py::isinstance<Scene>(h)) throw UsageError(what + ": must be a vdb_bake.Scene, got " + typeName(h));
    return h.cast<std::shared_ptr<Scene>>();
}

/// A Python function's parameters, in order, with their defaults, and the binding of a call's
/// arguments to them as Python binds a def's (by position, then by name, the rest their
/// defaults). vdb_bake binds them itself because pybind11's py::arg binding refuses a bad call
/// with a many-line TypeError listing the C++ signature: here an unknown keyword, one argument
/// too many and one given both by position and by name are each refused by name, as
/// vdb_bake.UsageError. A required argument defaults to None and is refused by its own check
/// ("scene: a Scene is needed"). The parameters are named once, here, for the binding and the
/// docstring.
template <size_t N>
class Signature {
public:
    using Param = std::pair<const char*, py::object>;
    Signature(std::string function, const Param (&params)[N], bool method)
        : mFunction(std::move(function)), mMethod(method) {
        std::copy(std::begin(params), std::end(params), mParams.begin());
    }

    std::array<py::object, N> bind(const py::args& args, const py::kwargs& kwargs) const {
        const std::string f = mFunction + "(): ";
        if (args.size() > N)
            throw UsageError(f + "takes at most " + std::to_string(N) + " positional arguments, got " +
                             std::to_string(args.size()));
        std::array<py::object, N> bound;
        for (size_t i = 0; i < args.size(); ++i) bound[i] = args[i];
        for (const auto& item : kwargs) {
            const std::string name = keyText(item.first);
            size_t i = 0;
            while (i < N && name != mParams[i].first) ++i;
            if (i == N) throw UsageError(f + "no argument named '" + name + "' (its arguments: " + names() + ")");
            if (bound[i]) throw UsageError(f + "got '" + name + "' both by position and by name");
            bound[i] = py::reinterpret_borrow<py::object>(item.second);
        }
        for (size_t i = 0; i < N; ++i)
            if (!bound[i]) bound[i] = mParams[i].second;
        return bound;
    }

    /// "name(self, a=None, b=1)", blank line, @p text: pybind11's own line would read
    /// (*args, **kwargs) (the module turns it off).
    std::string doc(const char* text) const {
        std::string sig = mFunction.substr(mFunction.rfind('.') + 1) + "(" + (mMethod ? "self" : "");
        for (size_t i = 0; i < N; ++i)
            sig += std::string(i || mMethod ? ", " : "") + mParams[i].first + "=" +
                   std::string(py::repr(mParams[i].second));
        return sig + ")\n\n" + text;
    }

    /// @p f, taking the N parameters as py::objects, as a function of (*args, **kwargs).
    template <typename F>
    auto function(F f) const {
        return [s = *this, f](const py::args& args, const py::kwargs& kwargs) {
            return std::apply(f, s.bind(args, kwargs));
        };
    }
    /// The same for a method of @p Self.
    template <typename Self, typename F>
    auto method(F f) const {
        return [s = *this, f](Self& self, const py::args& args, const py::kwargs& kwargs) {
            return std::apply(f, std::tuple_cat(std::forward_as_tuple(self), s.bind(args, kwargs)));
        };
    }

private:
    std::string names() const {
        std::string all;
        for (const Param& p : mParams) all += std::string(all.empty() ? "" : ", ") + p.first;
        return all;
    }
    std::string mFunction;
    std::array<Param, N> mParams;
    bool mMethod;
};

template <size_t N>
Signature<N> functionSignature(std::string function, const std::pair<const char*, py::object> (&params)[N]) {
    return Signature<N>(std::move(function), params, false);
}
template <size_t N>
Signature<N> methodSignature(std::string function, const std::pair<const char*, py::object> (&params)[N]) {
    return Signature<N>(std::move(function), params, true);
}

}  // namespace

PYBIND11_MODULE(vdb_bake, m) {
    m.doc() = "vdb_bake: diffuse global illumination baked into sparse octree textures on "
              "OpenVDB trees.\n\nScene.load / Scene.from_arrays -> bake() -> Cache (query, save) "
              "-> render(). Units: world units for positions, W/m^2 for irradiance, "
              "W/(sr m^2) for radiance. Errors are vdb_bake.Error with the CLI's one-line "
              "message, options named by their keywords; Ctrl-C stops a long call (KeyboardInterrupt) without leaving a file.";
    m.attr("__version__") = kVersion;
    // Each function binds its own arguments (Signature) and its docstring starts with its
    // signature; pybind11's would read (*args, **kwargs).
    py::options options;
    options.disable_function_signatures();
    const py::object none = py::none();
    const auto sceneLoad = functionSignature("Scene.load", {{"path", none}});
    const auto fromArrays = functionSignature("Scene.from_arrays", {
        {"vertices", none}, {"triangles", none}, {"material_indices", none}, {"materials", none},
        {"point_lights", py::list()}, {"spot_lights", py::list()}, {"directional_lights", py::list()},
        {"environment", none}, {"cameras", py::list()}, {"meters_per_unit", py::float_(1.0)},
        {"name", py::str("<arrays>")}, {"area_lights", py::list()}});
    const auto cacheLoad = functionSignature("Cache.load", {
        {"path", none}, {"scene", none}, {"knn", none}, {"threads", py::int_(0)}, {"memory_limit", none},
        {"progress", none}});
    // The defaults are the option structs' (a None is "not given": the job's default).
    const CacheWriteOptions writeDefaults;
    const PhotonOptions photonDefaults;
    const RenderOptions renderDefaults;
    const QueryJobOptions queryDefaults;
    const auto cacheSave = methodSignature("Cache.save", {
        {"path", none}, {"half", py::bool_(writeDefaults.half)},
        {"grid_style", py::str(gridStyleName(writeDefaults.gridStyle))}});
    const auto cacheQuery = methodSignature("Cache.query", {
        {"points", none}, {"normals", none}, {"filter", py::str(cacheFilterName(queryDefaults.filter))},
        {"footprints", none}, {"mip_bias", py::float_(queryDefaults.mipBias)}, {"threads", py::int_(0)},
        {"out", none}});
    const MeshLightOptions lightDefaults;
    const auto cacheLightMesh = methodSignature("Cache.light_mesh", {
        {"vertices", none}, {"triangles", none}, {"tolerance", none}, {"max_triangles", none},
        {"refine", py::bool_(lightDefaults.refine)}, {"filter", none}, {"threads", py::int_(0)},
        {"progress", none}});
    const auto exportFn = functionSignature("export", {
        {"bake", none}, {"scene", none}, {"output", none}, {"tolerance", none}, {"max_triangles", none},
        {"refine", py::bool_(lightDefaults.refine)}, {"filter", none}, {"knn", none},
        {"lightmap", py::bool_(true)}, {"lightmap_size", none},
        {"threads", py::int_(0)}, {"progress", none}, {"stats", none}});
    const auto bake = functionSignature("bake", {
        {"scene", none}, {"photons", py::int_(photonDefaults.photons)}, {"resolution", none},
        {"voxel_size", none}, {"radius", none}, {"max_depth", py::int_(photonDefaults.maxDepth)},
        {"seed", py::int_(photonDefaults.seed)},
        {"mip_levels", none}, {"target_error", none}, {"threads", py::int_(0)},
        {"memory_limit", none}, {"output", none}, {"half", none}, {"grid_style", none}, {"stats", none},
        {"progress", none}, {"voxels", none}});
    const auto render = functionSignature("render", {
        {"scene", none}, {"cache", none}, {"camera", none},
        {"mode", py::str(renderModeName(renderDefaults.mode))}, {"spp", py::int_(renderDefaults.spp)},
        {"width", py::int_(renderDefaults.width)}, {"height", py::int_(renderDefaults.height)},
        {"shade_spp", py::int_(renderDefaults.shadeSpp)}, {"gather_rays", none}, {"light_samples", none},
        {"path_depth", none}, {"seed", py::int_(renderDefaults.seed)},
        {"filter", py::str(cacheFilterName(RenderJobOptions{}.filter))}, {"mip_bias", none},
        {"threads", py::int_(0)}, {"memory_limit", none}, {"output", none},
        {"half", py::bool_(RenderJobOptions{}.half)}, {"progress", none}, {"stats", none}});

    gError = PyErr_NewExceptionWithDoc("vdb_bake.Error",
                                       "A vdb_bake error; str(e) is the CLI's one-line message, options named by their keywords.",
                                       PyExc_RuntimeError, nullptr);
    gInputError = PyErr_NewExceptionWithDoc("vdb_bake.InputError",
                                            "A file that cannot be read or written, or bad contents.",
                                            gError, nullptr);
    py::tuple usageBases = py::make_tuple(py::handle(gError), py::handle(PyExc_ValueError));
    gUsageError = PyErr_NewExceptionWithDoc("vdb_bake.UsageError",
                                            "An argument out of range or inconsistent with the others.",
                                            usageBases.ptr(), nullptr);
    m.add_object("Error", py::handle(gError));
    m.add_object("InputError", py::handle(gInputError));
    m.add_object("UsageError", py::handle(gUsageError));
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const Interrupted& e) {
            // Only reached when the job was interrupted without a Python error (not expected:
            // runJob re-raises the KeyboardInterrupt itself).
            PyErr_SetString(PyExc_KeyboardInterrupt, e.what());
        } catch (const UsageError& e) {
            PyErr_SetObject(gUsageError, text(e.what()).ptr());
        } catch (const InputError& e) {
            PyErr_SetObject(gInputError, text(e.what()).ptr());
        } catch (const Error& e) {
            PyErr_SetObject(gError, text(e.what()).ptr());
        }
    });

    py::class_<Scene, std::shared_ptr<Scene>>(m, "Scene",
        "A scene: world-space triangles with diffuse materials, lights and cameras.")
        .def(py::init([](const py::args&, const py::kwargs&) -> std::shared_ptr<Scene> {
            throw UsageError("Scene(): a scene is made by Scene.load(path) or "
                             "Scene.from_arrays(vertices, triangles, ...)");
        }))
        .def_static("load", sceneLoad.function([](py::object pathObject) {
                const std::string path = pathArg(pathObject, "path");
                // A JSON scene may be a FIFO (as `vdb_bake bake <(make_scene)`): its reader waits
                // in open(2) for a writer, where no interrupt reaches it. On Ctrl-C, connect and
                // leave as a writer, so the open returns (at end of file) and the job stops.
                std::function<void()> unblock;
                struct stat st;
                if (::stat(path.c_str(), &st) == 0 && S_ISFIFO(st.st_mode))
                    unblock = [path] {
                        const int fd = ::open(path.c_str(), O_WRONLY | O_NONBLOCK | O_CLOEXEC);
                        if (fd >= 0) ::close(fd);
                    };
                return runJob(0, 0, py::none(), [&](const JobContext& c) {
                    return std::make_shared<Scene>(loadSceneJob(path, c));
                }, unblock);
            }), sceneLoad.doc("Loads a .json scene file or a mesh (.obj, .ply, .gltf, .glb); path: str, bytes or "
            "os.PathLike. Raises InputError naming the file. A .json FIFO is read as the CLI "
            "reads it; Ctrl-C stops the wait for its writer.").c_str())
        .def_static("from_arrays", fromArrays.function([](py::object vertices, py::object triangles, py::object materialIndices,
                                      py::object materials, py::object pointLights, py::object spotLights,
                                      py::object directionalLights, py::object environment,
                                      py::object cameras, py::object metersPerUnit, py::object name,
                                      py::object areaLights) {
                return std::const_pointer_cast<Scene>(sceneFromPython(
                    vertices, triangles, materialIndices, materials, pointLights, spotLights,
                    directionalLights, environment, cameras, metersPerUnitArg(metersPerUnit),
                    strArg(name, "name"), areaLights));
            }),
            fromArrays.doc("A scene from arrays, copied: vertices (V, 3) float32 world space; triangles (T, 3) "
            "uint32 vertex indices, counter-clockwise = front; material_indices (T,) uint32 "
            "(None: all material 0); materials: dicts {name, albedo (0..1 per channel), emission "
            "(W/(sr m^2)), metallic, roughness, specular, transmission (each 0..1), ior (1..1e6)} "
            "(docs/SCENE_FORMAT.md, Materials); point_lights: {name, position, power (W), radius (Blender's, "
            "world units), soft_falloff (True: Blender's default)}; spot_lights: {name, "
            "position, direction, intensity (W/sr), inner_angle, outer_angle (radians), or blend (0..1, "
            "Blender's spot blend and edge) instead of inner_angle, radius, soft_falloff}; "
            "directional_lights: {name, direction (of travel), irradiance (W/m^2), angle (radians: "
            "Blender's sun angle, the disc's angular diameter)}; area_lights "
            "(Blender's): {name, position (centre), direction (the side it lights), x_axis (its "
            "local X; not needed for a disk), shape ('square', 'rectangle', 'disk', 'ellipse'), size, "
            "size_y (rectangle, ellipse), power (W)}; environment: "
            "radiance (W/(sr m^2)) or None; cameras: {name, eye, target, up, fov (degrees along "
            "the shorter image axis)}. Zero-area triangles are dropped (skipped_degenerate). "
            "Raises InputError naming the array and row.").c_str())
        .def_property_readonly("source", [](const Scene& s) { return pathText(s.sourcePath); },
                               "The file the scene was loaded from (or the from_arrays name).")
        .def_property_readonly("triangle_count", &Scene::triangleCount)
        .def_property_readonly("vertex_count", [](const Scene& s) { return s.positions.size(); })
        .def_property_readonly("skipped_degenerate", [](const Scene& s) { return s.skippedDegenerate; },
                               "Zero-area triangles dropped at import.")
        .def_property_readonly("meters_per_unit", [](const Scene& s) { return s.metersPerUnit; })
        .def_property_readonly("cameras", [](const Scene& s) {
                py::list names;
                for (const auto& c : s.cameras) names.append(text(c.name));
                return names;
            }, "Names of the scene's cameras, in order (render's default is the first).")
        .def_property_readonly("bounds", [](const Scene& s) {
                const Bounds b = s.bounds();
                return py::make_tuple(py::make_tuple(b.lo.x, b.lo.y, b.lo.z),
                                      py::make_tuple(b.hi.x, b.hi.y, b.hi.z));
            }, "((xmin, ymin, zmin), (xmax, ymax, zmax)), world units.")
        .def_property_readonly("content_hash", &Scene::contentHash,
                               "64-bit hash of geometry, materials and lights (a cache's scene_hash).")
        .def("__repr__", [](const Scene& s) {
            return text("<vdb_bake.Scene '" + s.sourcePath + "': " + std::to_string(s.triangleCount()) +
                        " triangles>");
        });

    py::class_<PyCache, std::shared_ptr<PyCache>>(m, "Cache",
        "A bake in memory: the octree cache (or a kd-tree photon map read from a file) and the "
        "scene it lights.")
        .def(py::init([](const py::args&, const py::kwargs&) -> std::shared_ptr<PyCache> {
            throw UsageError("Cache(): a cache is made by bake(scene) or Cache.load(path)");
        }))
        .def_static("load", cacheLoad.function([](py::object pathObject, py::object sceneObject, py::object knnObject,
                               py::object threadsObject, py::object memoryLimitObject,
                               py::object progressObject) {
                const std::string path = pathArg(pathObject, "path");
                const std::shared_ptr<Scene> scene = sceneArg(sceneObject, "scene", true);
                // None = 50; given, it is checked as the CLI's --knn is: in range, and only for a
                // kd-tree bake (which is read with its scene).
                const int knn = knnObject.is_none() ? kDefaultKnn : intArg(knnObject, "knn");
                if (!knnObject.is_none()) {
                    validateKnn(knn);
                    if (!scene || !isPhotonMap(cacheBackendOfFile(path)))
                        throw UsageError(VDB_OPT("knn") ": applies to the kd-tree backends, not octree (" + path + ")");
                }
                const int threads = intArg(threadsObject, "threads");
                const uint64_t memoryLimit = memoryLimitArg(memoryLimitObject);
                const py::object progress = progressArg(progressObject);
                auto c = std::make_shared<PyCache>();
                c->scene = scene;
                c->bake = runJob(threads, memoryLimit, progress, [&](const JobContext& ctx) {
                    return scene ? loadBakeJob(path, *scene, knn, ctx) : loadCacheJob(path, ctx);
                });
                return c;
            }), cacheLoad.doc("Reads a bake (octree or kd-tree .vdb). With scene: refused (InputError) when it was "
            "baked from another scene. Without (None): an octree cache for queries, checked against "
            "the scene render() is given (a kd-tree bake needs its scene). knn: photons per k-NN "
            "estimate of a kd-tree bake (None: 50; given, in [1, 100000] and only for a kd-tree "
            "bake, as --knn).").c_str())
        .def("save", cacheSave.method<const PyCache>([](const PyCache& c, py::object pathObject, py::object halfFloats,
                        py::object gridStyle) {
                const std::string path = pathArg(pathObject, "path");
                CacheWriteOptions w;
                w.half = boolArg(halfFloats, "half");  // the defaults are writeDefaults' (above)
                w.gridStyle = parseGridStyle(choiceArg(gridStyle, "grid_style"));
                runJob(0, 0, py::none(), [&](const JobContext& ctx) {
                    saveBakeJob(c.bake, path, w, ctx, c.scene.get());
                    return 0;
                });
            }), cacheSave.doc("Writes the octree cache as a .vdb (atomically: no file on error or Ctrl-C), with the "
            "display grids (density, emission, color or Cd: grid_style 'blender' or 'houdini'); "
            "half stores float grids as 16-bit. Refused (UsageError) as `bake -o` is: a path not "
            "ending in .vdb or naming a file of the cache's scene. A cache read by Cache.load has "
            "no albedo, so its file has no color and emission grids, and saving it over the file "
            "it was read from is refused.").c_str())
        .def_property_readonly("info", [](const PyCache& c) { return cacheInfo(c); },
            "The cache's metadata as a dict (keys as in the file, docs/CACHE_FORMAT.md): "
            "cache_backend, voxel_size (world units), resolution, scene_file, scene_hash, "
            "meters_per_unit, photons, radius (world units), seed, max_depth, mip_levels, voxels, "
            "clusters.")
        .def_property_readonly("stats", [](const PyCache& c) {
                return py::module_::import("json").attr("loads")(text(statsJson(c.bake.stats)));
            }, "The bake's stats as a dict: the JSON of `vdb_bake bake --stats` (for a loaded "
               "cache, what the file records and the read time).")
        .def_property_readonly("backend", [](const PyCache& c) { return cacheBackendName(c.bake.backend); })
        .def_property_readonly("scene", [](const PyCache& c) { return std::const_pointer_cast<Scene>(c.scene); })
        .def("query", cacheQuery.method<const PyCache>([](const PyCache& c, py::object points, py::object normals, py::object filter,
                         py::object footprints, py::object mipBias, py::object threadsObject, py::object out) {
                const int threads = intArg(threadsObject, "threads");
                const py::array p = checkedArray<float>(points, "points", 3, "float32");
                const py::array n = checkedArray<float>(normals, "normals", 3, "float32");
                const size_t count = size_t(p.shape(0));
                if (size_t(n.shape(0)) != count)
                    throw UsageError("normals: " + std::to_string(n.shape(0)) + " rows for " +
                                     std::to_string(count) + " points");
                py::array f;
                if (!footprints.is_none()) {
                    f = checkedArray<float>(footprints, "footprints", 0, "float32");
                    if (size_t(f.shape(0)) != count)
                        throw UsageError("footprints: " + std::to_string(f.shape(0)) + " rows for " +
                                         std::to_string(count) + " points");
                }
                py::array result;
                if (out.is_none()) {
                    result = py::array_t<float>({py::ssize_t(count), py::ssize_t(3)});
                } else {
                    result = checkedArray<float>(out, "out", 3, "float32");
                    if (size_t(result.shape(0)) != count)
                        throw UsageError("out: " + std::to_string(result.shape(0)) + " rows for " +
                                         std::to_string(count) + " points");
                    if (!result.writeable()) throw UsageError("out: the array is read-only");
                }
                QueryJobOptions o;
                o.filter = parseCacheFilter(choiceArg(filter, "filter"));
                o.mipBias = float(numberArg(mipBias, "mip_bias"));
                JobContext ctx;
                ctx.threads = threads;
                const auto* pp = static_cast<const openvdb::Vec3f*>(p.data());
                const auto* nn = static_cast<const openvdb::Vec3f*>(n.data());
                const float* ff = footprints.is_none() ? nullptr : static_cast<const float*>(f.data());
                auto* oo = static_cast<openvdb::Vec3f*>(result.mutable_data());
                {
                    py::gil_scoped_release release;
                    queryJob(c.bake, pp, nn, ff, oo, count, o, ctx);
                }
                return result;
            }),
            cacheQuery.doc("Irradiance (W/m^2) at points, world space, on the side of the surface the unit "
            "normals point to: (N, 3) float32 C-contiguous arrays, read in place (others are "
            "refused, naming the argument: convert with numpy.ascontiguousarray(a, "
            "dtype=numpy.float32)). Returns an (N, 3) float32 array (written into out when "
            "given). filter: 'nearest' (the voxel holding the point, as render's default), "
            "'trilinear' (level 0) or 'mip' (footprints (N,) float32: the world-space width of "
            "the ray cone per point; mip_bias levels added). Black where no cluster matches. "
            "Runs without the GIL on threads threads (0 = all cores); identical at any count.").c_str())
        .def("light_mesh", cacheLightMesh.method<const PyCache>([](const PyCache& c, py::object vertices,
                              py::object triangles, py::object tolerance, py::object maxTriangles,
                              py::object refine, py::object filter, py::object threadsObject,
                              py::object progressObject) {
                const py::array v = checkedArray<float>(vertices, "vertices", 3, "float32");
                const py::array t = checkedArray<uint32_t>(triangles, "triangles", 3, "uint32");
                std::vector<glm::vec3> positions(size_t(v.shape(0)));
                std::memcpy(positions.data(), v.data(), positions.size() * sizeof(glm::vec3));
                std::vector<std::array<uint32_t, 3>> tris(size_t(t.shape(0)));
                std::memcpy(tris.data(), t.data(), tris.size() * sizeof(tris[0]));
                MeshLightOptions o;
                if (!tolerance.is_none()) o.tolerance = float(numberArg(tolerance, "tolerance"));
                if (!maxTriangles.is_none()) {
                    const long long n = PyLong_AsLongLong(wholeNumber(maxTriangles, "max_triangles").ptr());
                    if (PyErr_Occurred()) {
                        PyErr_Clear();
                        throw UsageError("max_triangles: out of range");
                    }
                    o.maxTriangles = int64_t(n);
                }
                o.refine = boolArg(refine, "refine");
                std::optional<CacheFilter> f;
                if (!filter.is_none()) f = parseCacheFilter(choiceArg(filter, "filter"));
                const int threads = intArg(threadsObject, "threads");
                const py::object progress = progressArg(progressObject);
                MeshLightStats st;
                const LitMesh mesh = runJob(threads, 0, progress, [&](const JobContext& ctx) {
                    return lightMeshJob(c.bake, positions, tris, o, f, &st, ctx);
                });
                const py::ssize_t nv = py::ssize_t(mesh.positions.size()),
                                  nt = py::ssize_t(mesh.triangles.size());
                py::array_t<float> outV({nv, py::ssize_t(3)});
                std::memcpy(outV.mutable_data(), mesh.positions.data(), size_t(nv) * 12);
                py::array_t<uint32_t> outT({nt, py::ssize_t(3)});
                std::memcpy(outT.mutable_data(), mesh.triangles.data(), size_t(nt) * 12);
                py::array_t<uint32_t> outP(nt);
                std::memcpy(outP.mutable_data(), mesh.parent.data(), size_t(nt) * 4);
                py::array_t<float> outB({nt, py::ssize_t(3), py::ssize_t(3)});
                std::memcpy(outB.mutable_data(), mesh.barycentric.data(), size_t(nt) * 36);
                py::array_t<float> outL({nt, py::ssize_t(3), py::ssize_t(3)});
                std::memcpy(outL.mutable_data(), mesh.light.data(), size_t(nt) * 36);
                py::array_t<bool> outS(nt);
                for (py::ssize_t i = 0; i < nt; ++i) outS.mutable_data()[i] = mesh.backSide[size_t(i)] != 0;
                py::dict stats;
                stats["input_triangles"] = st.inputTriangles;
                stats["output_triangles"] = st.outputTriangles;
                stats["lookups"] = st.lookups;
                stats["rounds"] = st.rounds;
                stats["capped"] = st.capped;
                stats["worst_error"] = st.worstError;
                stats["back_side_triangles"] = st.backSideTriangles;
                py::dict r;
                r["vertices"] = outV;
                r["triangles"] = outT;
                r["parent"] = outP;
                r["barycentric"] = outB;
                r["light"] = outL;
                r["back_side"] = outS;
                r["stats"] = stats;
                return r;
            }),
            cacheLightMesh.doc("The baked light of a triangle mesh, refined where the light changes faster than "
            "its corners can hold (what `vdb_bake export` writes as vertex colours and the Blender "
            "add-on as a colour attribute). vertices (V, 3) float32 world space, triangles (T, 3) "
            "uint32, counter-clockwise front. Returns a dict: vertices (V', 3) and triangles (T', 3) "
            "of the refined mesh (the input's vertices first), parent (T',) the input triangle of "
            "each, barycentric (T', 3, 3) each corner's weights of its parent's corners, light "
            "(T', 3, 3) each corner's diffuse light E/pi in W/(sr m^2) (a white Lambert surface's "
            "radiance: shade with albedo x light), back_side (T',) where the light is the back "
            "side's (the front receives none), stats. tolerance (None: 0.05): largest relative "
            "error of the interpolation at an edge midpoint or triangle centre; max_triangles "
            "(None: 2000000) caps the refined mesh; refine=False lights the corners only; filter "
            "'trilinear' (None, octree) or 'nearest'. Edges are not split below the cache's voxel.").c_str())
        .def("__repr__", [](const PyCache& c) {
            std::string s = std::string("<vdb_bake.Cache ") + cacheBackendName(c.bake.backend);
            if (c.bake.cache)
                s += ": " + std::to_string(c.bake.cache->voxelCount()) + " voxels, " +
                     std::to_string(c.bake.cache->clusters().size()) + " clusters";
            return s + ">";
        });

    m.def("bake", bake.function([](py::object sceneObject, py::object photons, py::object resolution,
                     py::object voxelSize, py::object radius, py::object maxDepth, py::object seed,
                     py::object mipLevels, py::object targetError, py::object threadsObject,
                     py::object memoryLimitObject, py::object output, py::object halfFloats,
                     py::object gridStyle, py::object stats, py::object progressObject,
                     py::object voxels) {
            const std::shared_ptr<Scene> scene = sceneArg(sceneObject, "scene", false);
            const int threads = intArg(threadsObject, "threads");
            const uint64_t memoryLimit = memoryLimitArg(memoryLimitObject);
            const py::object progress = progressArg(progressObject);
            BakeJobOptions o;
            // Not None is given, as a flag given to the CLI: the job's validate sees the same.
            o.photons.photons = photonsArg(photons);
            if (!resolution.is_none()) o.voxelize.grid.resolution = intArg(resolution, "resolution");
            if (!voxelSize.is_none()) o.voxelize.grid.voxelSize = numberArg(voxelSize, "voxel_size");
            // None = automatic; a radius given must be > 0, as the CLI's --radius (which has no
            // value for "automatic": it is the flag not given).
            if (!radius.is_none()) {
                o.photons.radius = numberArg(radius, "radius");
                if (!(o.photons.radius > 0)) throw UsageError("radius: must be > 0");
                if (!std::isfinite(o.photons.radius)) throw UsageError("radius: must be a positive finite number");
            }
            o.photons.maxDepth = intArg(maxDepth, "max_depth");
            o.photons.seed = unsignedArg(seed, "seed");
            if (!targetError.is_none()) {  // None: not given, as no --target-error; 0 is refused as there
                o.photons.targetError = numberArg(targetError, "target_error");
                if (!(o.photons.targetError > 0.0 && o.photons.targetError <= 1.0))
                    throw UsageError(kTargetErrorRange);
            }
            if (!mipLevels.is_none()) o.voxelize.mipLevels = intArg(mipLevels, "mip_levels");
            // half=False is the default's value, not a file style asked for (as no --half is).
            if (!halfFloats.is_none()) o.voxelize.file.half = boolArg(halfFloats, "half");
            if (!gridStyle.is_none()) o.voxelize.file.gridStyle = parseGridStyle(choiceArg(gridStyle, "grid_style"));
            if (!output.is_none()) o.voxelize.output = pathArg(output, "output");
            if (!stats.is_none()) o.statsPath = pathArg(stats, "stats");
            if (!voxels.is_none()) o.voxels = pathArg(voxels, "voxels");
            o.keepAlbedo = true;  // so Cache.save writes the display grids
            validate(o);
            auto c = std::make_shared<PyCache>();
            c->scene = scene;
            c->bake = runJob(threads, memoryLimit, progress, [&](const JobContext& ctx) { return bakeJob(*scene, o, ctx); });
            return c;
        }),
        bake.doc("Bakes scene into an octree cache, as `vdb_bake bake`: voxelize at resolution voxels "
        "along the longest axis (None: 256) or voxel_size world units, trace photons photons "
        "(seed; max_depth hits each; radius world units, None = automatic; target_error > 0: rounds "
        "until the estimated relative error is below it, photons at most), build mip_levels MIP "
        "levels (None: 0). output: also write the .vdb (atomically; half, grid_style as "
        "Cache.save, given only with output); stats: also write the stats JSON. voxels: read the unlit "
        "cache `vdb_bake voxelize -o` wrote for this scene instead of voxelizing (as --voxels: the "
        "same bits; resolution/voxel_size may be left None). threads: 0 = all "
        "cores (the result is identical at any count). progress(stage: str, done: int, total: "
        "int) is called on the calling thread (total 0: a stage that cannot count); an exception "
        "it raises stops the bake and leaves no file. Ctrl-C raises KeyboardInterrupt within "
        "~0.1 s and leaves no file.").c_str());

    m.def("render", render.function([](py::object sceneObject, py::object cacheObject, py::object camera,
                       py::object mode, py::object spp, py::object width, py::object height, py::object shadeSpp,
                       py::object gatherRays, py::object lightSamples, py::object pathDepth,
                       py::object seed, py::object filter, py::object mipBias, py::object threadsObject,
                       py::object memoryLimitObject, py::object output, py::object halfFloats,
                       py::object progressObject, py::object statsObject) {
            const std::shared_ptr<Scene> scene = sceneArg(sceneObject, "scene", false);
            std::shared_ptr<PyCache> cache;
            if (!cacheObject.is_none()) {
                if (!py::isinstance<PyCache>(cacheObject))
                    throw UsageError("cache: must be a vdb_bake.Cache or None, got " + typeName(cacheObject));
                cache = cacheObject.cast<std::shared_ptr<PyCache>>();
            }
            const int threads = intArg(threadsObject, "threads");
            const uint64_t memoryLimit = memoryLimitArg(memoryLimitObject);
            // numpy before the job: the image is returned as an array, and numpy imported then,
            // after the memory check, put ~20 MiB past a memory_limit.
            py::module_::import("numpy");
            const py::object progress = progressArg(progressObject);
            RenderJobOptions o;
            o.render.mode = parseRenderMode(choiceArg(mode, "mode"));
            o.render.spp = intArg(spp, "spp");
            o.render.width = intArg(width, "width");
            o.render.height = intArg(height, "height");
            o.render.shadeSpp = intArg(shadeSpp, "shade_spp");
            // Given = not None, as the CLI's flags given: validate refuses one the mode ignores.
            if (!gatherRays.is_none()) o.render.gatherRays = intArg(gatherRays, "gather_rays");
            if (!lightSamples.is_none()) o.render.lightSamples = intArg(lightSamples, "light_samples");
            if (!pathDepth.is_none()) o.render.maxDepth = intArg(pathDepth, "path_depth");
            o.render.seed = unsignedArg(seed, "seed");  // also the in-memory bake's (render_job.h)
            o.camera = cameraSelection(camera);
            o.filter = parseCacheFilter(choiceArg(filter, "filter"));
            if (!mipBias.is_none()) o.mipBias = numberArg(mipBias, "mip_bias");
            if (!output.is_none()) {
                if (py::isinstance<py::str>(output) || py::isinstance<py::bytes>(output) ||
                    py::hasattr(output, "__fspath__")) {
                    o.outputs.push_back(pathArg(output, "output"));
                } else {
                    if (!py::isinstance<py::sequence>(output))
                        throw UsageError("output: must be a path or a list of paths, got " + typeName(output));
                    size_t i = 0;
                    for (const py::handle& h : output)
                        o.outputs.push_back(pathArg(h, "output[" + std::to_string(i++) + "]"));
                }
            }
            o.half = boolArg(halfFloats, "half");
            // stats: a path gets the JSON `render --stats` writes, a dict the same as a dict.
            const bool statsDict = py::isinstance<py::dict>(statsObject);
            if (!statsObject.is_none() && !statsDict) o.statsPath = pathArg(statsObject, "stats");
            RenderJobResult r = runJob(threads, memoryLimit, progress, [&](const JobContext& ctx) {
                // renderJob refuses a bake of another scene.
                if (cache) return renderJob(*scene, cache->bake, o, ctx);
                return renderJob(*scene, o, ctx);
            });
            if (statsDict) {
                statsObject.attr("clear")();
                statsObject.attr("update")(py::module_::import("json").attr("loads")(text(statsJson(r.stats))));
            }
            auto* image = new std::vector<float>(std::move(r.image.rgb));
            py::capsule owner(image, [](void* v) { delete static_cast<std::vector<float>*>(v); });
            return py::array_t<float>({py::ssize_t(r.image.height), py::ssize_t(r.image.width), py::ssize_t(3)},
                                      image->data(), owner);
        }),
        render.doc("Renders scene from cache, as `vdb_bake render`, and returns the image as an (height, "
        "width, 3) float32 array of linear radiance, W/(sr m^2), top row first. camera: None "
        "(the scene's first), a camera name, or a dict {eye, target, up, fov (degrees)}. mode: "
        "'direct', 'gather' or 'path' (no cache: refused with one). cache None: bake in memory "
        "first with bake()'s defaults and this seed (or path trace); an unlit (voxelized) cache "
        "is refused. gather_rays, light_samples (gather mode; None: 4, 1), path_depth (path "
        "mode; None: 64): refused in the other modes. output: also write these .png/.exr files "
        "(distinct; half: .exr as half, refused without one). stats: a path to write the stats JSON "
        "of `render --stats` to, or a dict to fill with it. Other options as the CLI's flags. "
        "An exception of progress or Ctrl-C (KeyboardInterrupt) stops it and leaves no file.").c_str());

    m.def("export", exportFn.function([](py::object bakeObject, py::object sceneObject, py::object output,
                                         py::object tolerance, py::object maxTriangles, py::object refine,
                                         py::object filter, py::object knn, py::object lightmap,
                                         py::object lightmapSize, py::object threadsObject,
                                         py::object progressObject, py::object statsObject) {
            ExportJobOptions o;
            o.bake = pathArg(bakeObject, "bake");
            if (!sceneObject.is_none()) o.scene = pathArg(sceneObject, "scene");
            o.output = pathArg(output, "output");
            if (!tolerance.is_none()) o.light.tolerance = float(numberArg(tolerance, "tolerance"));
            if (!maxTriangles.is_none()) {
                const long long n = PyLong_AsLongLong(wholeNumber(maxTriangles, "max_triangles").ptr());
                if (PyErr_Occurred()) {
                    PyErr_Clear();
                    throw UsageError("max_triangles: out of range");
                }
                o.light.maxTriangles = int64_t(n);
            }
            o.light.refine = boolArg(refine, "refine");
            if (!filter.is_none()) o.filter = parseCacheFilter(choiceArg(filter, "filter"));
            if (!knn.is_none()) o.knn = intArg(knn, "knn");
            o.lightmaps = boolArg(lightmap, "lightmap");
            if (!lightmapSize.is_none()) o.lightmap.size = intArg(lightmapSize, "lightmap_size");
            const int threads = intArg(threadsObject, "threads");
            const py::object progress = progressArg(progressObject);
            const bool statsDict = py::isinstance<py::dict>(statsObject);
            if (!statsObject.is_none() && !statsDict) o.statsPath = pathArg(statsObject, "stats");
            validate(o);
            const ExportJobResult r = runJob(threads, 0, progress, [&](const JobContext& ctx) {
                return exportJob(o, ctx);
            });
            if (statsDict) {
                statsObject.attr("clear")();
                statsObject.attr("update")(py::module_::import("json").attr("loads")(text(statsJson(r.stats))));
            }
        }),
        exportFn.doc("Writes the bake at path bake where other renderers use it, as `vdb_bake export`: the "
        "output's extension picks the format: .glb (the scene's meshes with the baked light as "
        "COLOR_0), .usda (a USD stage of them and a volume of the bake's grids), .nvdb (the cache as "
        "NanoVDB grids). scene: the scene file it lights (needed for .glb and .usda). tolerance "
        "(None: 0.05), max_triangles (None: 2000000), refine, filter ('trilinear' or 'nearest'; "
        "None: trilinear) shape the lit meshes and are refused for .nvdb. lightmap (.glb): False puts "
        "vertex colours on meshes with a second UV set too, which otherwise get a lightmap texture; "
        "lightmap_size: its texels per side (None: half a voxel per texel). stats: a path for the JSON "
        "of `export --stats`, or a dict to fill with it. Atomic: no file on error or Ctrl-C.").c_str());
}
