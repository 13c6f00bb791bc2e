// The image module, libvdb_bake_image.so: util/image_codec.h's interface on OpenImageIO. Built
// and loaded on its own (see the header); it links OpenImageIO and nothing of vdb_bake, and it
// throws nothing across the interface (OpenImageIO reports by return value; a std::bad_alloc
// is caught here and reported as text).
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <exception>
#include <mutex>
#include <memory>
#include <string>
#include <vector>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include "vdb_bake/util/image_codec.h"

namespace vdb_bake {
namespace {

namespace OIIO = OIIO_NAMESPACE;

// OpenImageIO's message, its first line, without trailing blanks.
std::string firstLine(std::string s) {
    const size_t nl = s.find('\n');
    if (nl != std::string::npos) s.resize(nl);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\r')) s.pop_back();
    return s;
}

// libpng's default error and warning handlers, which OpenImageIO 2.4's PNG reader keeps, print
// "libpng error: ..." to stderr themselves (a truncated texture gave that line and then vdb_bake's
// own). While OIIO reads, stderr goes to a temporary file; afterwards every line that is no
// libpng error goes back to stderr as it was written (a libpng warning, another thread's line),
// and the libpng errors are kept for the reader's message. Readers are serialised by the mutex
// (the library reads one image at a time anyway).
class StderrCapture {
public:
    StderrCapture() {
        std::fflush(stderr);
        mSaved = ::dup(2);
        mFile = std::tmpfile();
        if (mSaved < 0 || !mFile || ::dup2(::fileno(mFile), 2) < 0) restore();
    }
    ~StderrCapture() { finish(); }
    /// Restores stderr; returns the libpng errors captured, "; "-separated.
    std::string finish() {
        if (!mFile) return mErrors;
        std::fflush(stderr);
        ::dup2(mSaved, 2);
        std::rewind(mFile);
        char line[1024];
        while (std::fgets(line, sizeof line, mFile)) {
            std::string l(line);
            if (l.rfind("libpng error: ", 0) == 0) {
                while (!l.empty() && (l.back() == '\n' || l.back() == '\r')) l.pop_back();
                mErrors += (mErrors.empty() ? "" : "; ") + l;
            } else {
                std::fputs(line, stderr);
            }
        }
        std::fflush(stderr);
        restore();
        return mErrors;
    }

private:
    void restore() {
        if (mFile) std::fclose(mFile);
        if (mSaved >= 0) ::close(mSaved);
        mFile = nullptr;
        mSaved = -1;
    }
    int mSaved = -1;
    std::FILE* mFile = nullptr;
    std::string mErrors;
};

std::mutex gReadMutex;

// OIIO's message, with what libpng printed if OIIO's does not already say it.
std::string withLibpng(std::string oiio, const std::string& libpng) {
    oiio = firstLine(oiio);
    if (libpng.empty() || oiio.find(libpng.substr(14)) != std::string::npos) return oiio;
    return oiio.empty() ? libpng : oiio + " (" + libpng + ")";
}

PixelType fromOiio(OIIO::TypeDesc t) {
    switch (OIIO::TypeDesc::BASETYPE(t.basetype)) {
        case OIIO::TypeDesc::UINT8:
            return PixelType::UInt8;
        case OIIO::TypeDesc::UINT16:
            return PixelType::UInt16;
        case OIIO::TypeDesc::HALF:
            return PixelType::Half;
        case OIIO::TypeDesc::FLOAT:
            return PixelType::Float;
        case OIIO::TypeDesc::DOUBLE:
            return PixelType::Double;
        default:
            return PixelType::Other;
    }
}

OIIO::TypeDesc toOiio(PixelType t) {
    switch (t) {
        case PixelType::UInt8:
            return OIIO::TypeDesc::UINT8;
        case PixelType::UInt16:
            return OIIO::TypeDesc::UINT16;
        case PixelType::Half:
            return OIIO::TypeDesc::HALF;
        case PixelType::Double:
            return OIIO::TypeDesc::DOUBLE;
        default:
            return OIIO::TypeDesc::FLOAT;
    }
}

class OiioReader final : public ImageReader {
public:
    OiioReader(std::unique_ptr<OIIO::Filesystem::IOMemReader> proxy,
               std::unique_ptr<OIIO::ImageInput> in)
        : mProxy(std::move(proxy)), mIn(std::move(in)) {
        const OIIO::ImageSpec& s = mIn->spec();
        mInfo.width = s.width;
        mInfo.height = s.height;
        mInfo.depth = s.depth;
        mInfo.channels = s.nchannels;
        mInfo.x = s.x;
        mInfo.y = s.y;
        mInfo.fullX = s.full_x;
        mInfo.fullY = s.full_y;
        mInfo.fullWidth = s.full_width;
        mInfo.fullHeight = s.full_height;
        mInfo.type = fromOiio(s.format);
        mInfo.channelBytes = s.format.size();
        mInfo.formatName = mIn->format_name();
    }
    ~OiioReader() override {
        if (mIn) mIn->close();
    }
    const ImageInfo& info() const override { return mInfo; }
    bool read(int channels, PixelType type, void* pixels) override {
        std::lock_guard<std::mutex> lock(gReadMutex);
        StderrCapture capture;
        try {
            const bool ok = mIn->read_image(0, 0, 0, channels, toOiio(type), pixels);
            const std::string libpng = capture.finish();
            if (!ok) mError = withLibpng(mIn->geterror(), libpng);
            return ok;
        } catch (const std::exception& e) {
            mError = withLibpng(e.what(), capture.finish());
            return false;
        }
    }
    std::string error() override {
        std::string e = mError.empty() ? firstLine(mIn->geterror()) : mError;
        mError.clear();
        return e;
    }

private:
    std::unique_ptr<OIIO::Filesystem::IOMemReader> mProxy;  // before mIn: it reads from it
    std::unique_ptr<OIIO::ImageInput> mIn;
    ImageInfo mInfo;
    std::string mError;
};

class OiioCodec final : public ImageCodec {
public:
    std::unique_ptr<ImageReader> open(const std::string& path, const std::string* memory,
                                      std::string& error) const override {
        std::lock_guard<std::mutex> lock(gReadMutex);
        StderrCapture capture;
        try {
            std::unique_ptr<OIIO::Filesystem::IOMemReader> proxy;
            if (memory)
                proxy =
                    std::make_unique<OIIO::Filesystem::IOMemReader>(memory->data(), memory->size());
            auto in = OIIO::ImageInput::open(path, nullptr, proxy.get());
            const std::string libpng = capture.finish();
            if (!in) {
                error = withLibpng(OIIO::geterror(), libpng);
                return nullptr;
            }
            return std::make_unique<OiioReader>(std::move(proxy), std::move(in));
        } catch (const std::exception& e) {
            error = withLibpng(e.what(), capture.finish());
            return nullptr;
        }
    }

    bool encode(const std::string& path, const ImageEncoding& encoding, PixelType pixelType,
                const void* pixels, std::vector<unsigned char>& bytes,
                std::string& error) const override {
        try {
            OIIO::ImageSpec spec(encoding.width, encoding.height, encoding.channels,
                                 toOiio(encoding.fileType));
            if (!encoding.channelNames.empty()) spec.channelnames = encoding.channelNames;
            if (encoding.alphaChannel >= 0) spec.alpha_channel = encoding.alphaChannel;
            for (const ImageAttribute& a : encoding.attributes) {
                if (a.kind == ImageAttribute::Kind::Text) {
                    spec.attribute(a.name, a.text);
                } else if (a.kind == ImageAttribute::Kind::Int) {
                    spec.attribute(a.name, a.integer);
                } else if (a.floats.size() == 1) {
                    spec.attribute(a.name, a.floats[0]);
                } else {
                    spec.attribute(a.name,
                                   OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, int(a.floats.size())),
                                   a.floats.data());
                }
            }
            OIIO::Filesystem::IOVecOutput proxy(bytes);
            auto out = OIIO::ImageOutput::create(path, &proxy);
            if (!out) {
                error = "cannot create image writer";
                OIIO::geterror();  // clear it: OIIO keeps it per thread
                return false;
            }
            if (!out->supports("ioproxy")) {
                error = "the image writer for this format cannot write to memory";
                return false;
            }
            bool ok = out->open(path, spec) && out->write_image(toOiio(pixelType), pixels);
            ok = out->close() && ok;
            if (!ok) error = "cannot write image: " + firstLine(out->geterror());
            return ok;
        } catch (const std::exception& e) {
            error = "cannot write image: " + firstLine(e.what());
            return false;
        }
    }
};

}  // namespace
}  // namespace vdb_bake

extern "C" __attribute__((visibility("default"))) const vdb_bake::ImageCodec*
VDB_BAKE_IMAGE_CODEC_ENTRY() {
    static const vdb_bake::OiioCodec codec;
    return &codec;
}
