#include "vdb_bake/vdbio/vdb_file.h"

#include <cerrno>
#include <cinttypes>
#include <cstring>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "vdb_bake/cache/cache.h"

namespace vdb_bake {

namespace {
// io::File's writer with our own stream: Archive::write is what File::write calls, protected.
class CheckedVdbWriter : public openvdb::io::File {
public:
    explicit CheckedVdbWriter(const std::string& path) : openvdb::io::File(path) {}
    void writeTo(std::ostream& os, const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& meta) const {
        openvdb::io::Archive::write(os, grids, /*seekable=*/true, meta);
    }
};
}  // namespace

uint64_t writeVdbFile(AtomicOutput& out, const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& meta) {
    const std::string& name = out.finalPath();
    std::ofstream os(out.tempPath(), std::ios::out | std::ios::binary | std::ios::trunc);
    if (!os) throw InputError(name + ": cannot write: cannot open " + out.tempPath());
    errno = 0;
    try {
        CheckedVdbWriter(out.tempPath()).writeTo(os, grids, meta);
    } catch (const std::exception& e) {
        throw InputError(name + ": cannot write VDB: " + conciseMessage(e.what()));
    }
    os.seekp(0, std::ios::end);
    const std::streamoff end = os.tellp();
    os.close();
    if (os.fail() || end <= 0) {
        // The stream keeps no reason; errno still holds the failed write's (ENOSPC, EIO...).
        const int err = errno;
        throw InputError(name + ": cannot write: " +
                         (err ? std::string(std::strerror(err)) : "the write failed (disk full or I/O error)"));
    }
    return uint64_t(end);
}

template <typename Fn>
auto CheckedVdbFile::guarded(Fn&& fn) {
    try {
        return fn();
    } catch (const InputError&) {
        throw;
    } catch (const std::exception& e) {
        throw InputError(mPath + ": not a readable VDB file (" + conciseMessage(e.what()) + ")");
    }
}

CheckedVdbFile::CheckedVdbFile(const std::string& path) : mPath(path), mFile(path) {
    initOpenVdb();
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw InputError(path + ": no such file");
    if (std::filesystem::is_directory(path, ec)) throw InputError(path + ": is a directory");
    mEntries = checkVdbFileStructure(path);
    guarded([&] {
        mFile.open(/*delayLoad=*/false);  // the check above walked the bytes OpenVDB reads now
        mMeta = mFile.getMetadata();
        return 0;
    });
}

CheckedVdbFile::~CheckedVdbFile() {
    try {
        if (mFile.isOpen()) mFile.close();
    } catch (...) {  // closing a file that was only read cannot lose data
    }
}

openvdb::GridPtrVecPtr CheckedVdbFile::grids() {
    return guarded([&] { return mFile.getGrids(); });
}

openvdb::GridPtrVecPtr CheckedVdbFile::gridMetadata() {
    return guarded([&] { return mFile.readAllGridMetadata(); });
}

openvdb::GridBase::Ptr CheckedVdbFile::grid(const std::string& name) {
    try {
        return mFile.readGrid(name);
    } catch (const std::exception& e) {
        throw InputError(mPath + ": cannot read grid '" + name + "' (" + conciseMessage(e.what()) + ")");
    }
}

std::string hashHex(uint64_t h) {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016" PRIx64, h);
    return buf;
}

uint64_t requireHashMeta(const std::string& path, const openvdb::MetaMap& meta, const std::string& key) {
    const std::string hash = requireMeta<std::string>(path, meta, key);
    char* end = nullptr;
    const uint64_t h = std::strtoull(hash.c_str(), &end, 16);
    if (hash.size() != 16 || *end != '\0')
        throw InputError(path + ": metadata '" + key + "' is not a 16-digit hex number");
    return h;
}

}  // namespace vdb_bake
