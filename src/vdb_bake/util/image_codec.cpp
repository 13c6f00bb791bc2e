// Finding and loading the image module (util/image_codec.h).
//
// Where it is looked for, in order:
// 1. beside the program or module that holds this code, where `cmake --install` puts it: from
//    <prefix>/bin/vdb_bake and from the Python module in <prefix>/<python dir>, the relative paths
//    VDB_BAKE_IMAGE_MODULE_FROM_BIN and _FROM_PYTHON (src/CMakeLists.txt), so a moved prefix still
//    finds it;
// 2. by its name through the dynamic linker: a program that links the installed static library
//    has <prefix>/<libdir>/vdb_bake in its run path (cmake/vdb_bake-config.cmake.in);
// 3. in the build tree, VDB_BAKE_IMAGE_MODULE_BUILD (the CLI, tests and Python module built here).
// The environment variable VDB_BAKE_IMAGE_MODULE, when set, is the only place looked at (a
// package that puts the module elsewhere; the tests of a missing module): a file, relative to the
// working directory unless absolute.
#include "vdb_bake/util/image_codec.h"

#include <dlfcn.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <string>
#include <vector>

#include "vdb_bake/util/error.h"

#ifndef VDB_BAKE_IMAGE_MODULE_BUILD
#error \
    "VDB_BAKE_IMAGE_MODULE_BUILD (the module's path in the build tree) is set by src/CMakeLists.txt"
#endif

namespace vdb_bake {
namespace {

#define VDB_BAKE_STR2(x) #x
#define VDB_BAKE_STR(x) VDB_BAKE_STR2(x)
constexpr const char* kModuleName = "libvdb_bake_image.so";
constexpr const char* kEntry = VDB_BAKE_STR(VDB_BAKE_IMAGE_CODEC_ENTRY);

// The file of the program or shared object this function is compiled into.
std::filesystem::path thisObject() {
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::path exe = fs::canonical("/proc/self/exe", ec);
    Dl_info info{};
    if (dladdr(reinterpret_cast<void*>(&thisObject), &info) && info.dli_fname &&
        info.dli_fname[0]) {
        // The main program's entry is named as it was started (argv[0], maybe relative): an
        // absolute name that is not the program is a shared object (the Python module).
        const fs::path named(info.dli_fname);
        if (named.is_absolute()) {
            const fs::path real = fs::canonical(named, ec);
            if (!ec && real != exe) return real;
        }
    }
    return exe;
}

std::atomic<const ImageCodec*> gCodec{nullptr};
std::once_flag gOnce;
std::string gFailure;

void load() {
    std::vector<std::string> tried;
    std::vector<std::string> candidates;
    const char* given = std::getenv("VDB_BAKE_IMAGE_MODULE");
    if (given && given[0]) {
        // A file, relative to the working directory when not absolute: a bare "mod.so" would be
        // a library name the dynamic linker looks up elsewhere.
        std::error_code ec;
        const std::filesystem::path file = std::filesystem::absolute(given, ec);
        candidates.push_back(ec ? std::string(given) : file.lexically_normal().string());
    } else {
        const std::filesystem::path dir = thisObject().parent_path();
        if (!dir.empty())
            for (const char* rel :
                 {VDB_BAKE_IMAGE_MODULE_FROM_BIN, VDB_BAKE_IMAGE_MODULE_FROM_PYTHON})
                candidates.push_back((dir / rel / kModuleName).lexically_normal().string());
        candidates.push_back(kModuleName);
        candidates.push_back(VDB_BAKE_IMAGE_MODULE_BUILD);
    }
    std::string why;
    for (const std::string& c : candidates) {
        std::error_code ec;
        const bool byName = c.find('/') == std::string::npos;
        // Only a regular file is opened: dlopen of a FIFO waits for a writer (for ever).
        if (!byName && !std::filesystem::is_regular_file(c, ec)) {
            if (std::filesystem::exists(c, ec))
                why = c + " is not a regular file";
            else if (given && given[0])
                why = c + ": no such file";
            tried.push_back(c);
            continue;
        }
        // RTLD_LOCAL: OpenImageIO's symbols stay out of the program's (Blender, which loads the
        // Python module, has an OpenImageIO of its own).
        void* handle = dlopen(c.c_str(), RTLD_NOW | RTLD_LOCAL);
        if (!handle) {
            const char* e = dlerror();
            if (!byName ||
                (e && std::string(e).find("cannot open shared object file") == std::string::npos))
                why = conciseMessage(e ? e : "dlopen failed");
            tried.push_back(c);
            continue;
        }
        using Entry = const ImageCodec* (*)();
        auto entry = reinterpret_cast<Entry>(dlsym(handle, kEntry));
        if (!entry) {
            why = c + " has no " + kEntry + " (a module of another vdb_bake version)";
            dlclose(handle);
            tried.push_back(c);
            continue;
        }
        gCodec = entry();  // the handle stays open for the life of the process
        return;
    }
    std::string list;
    for (const std::string& t : tried) list += (list.empty() ? "" : ", ") + t;
    gFailure = std::string("image support is missing: cannot load ") + kModuleName + " (tried " +
               list + (given && given[0] ? ", as VDB_BAKE_IMAGE_MODULE says" : "") + ")" +
               (why.empty() ? "" : ": " + why) + "; reinstall vdb_bake";
}

}  // namespace

const ImageCodec& imageCodec() {
    std::call_once(gOnce, load);
    const ImageCodec* codec = gCodec.load();
    if (!codec) throw Error(gFailure);
    return *codec;
}

bool imageCodecLoaded() {
    return gCodec.load() != nullptr;
}

}  // namespace vdb_bake
