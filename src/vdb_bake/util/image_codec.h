// Image decoding and encoding, the only door to OpenImageIO.
//
// OpenImageIO lives in a module of its own, libvdb_bake_image.so (util/image_codec_oiio.cpp),
// which the library loads the first time an image is read or written. Debian's libOpenImageIO
// brings 260 shared libraries with it (OpenCV, GDAL, FFmpeg, DCMTK, ...): linked into every
// program, their relocation cost ~0.35 s of CPU at the start of each process, in every short CLI
// run, farm shard and test, whether it touched an image or not (docs/BENCHMARKS.md, "CLI
// start-up"). Behind this interface a bake without textures never loads them.
//
// The interface is plain C++ between two parts of one build (same compiler and standard
// library): no OpenImageIO type crosses it, and the module reports failures by text, never by
// an exception, so the library alone decides what a user sees.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace vdb_bake {

/// A channel's type in a file or in memory.
enum class PixelType : int { UInt8, UInt16, Half, Float, Double, Other };

/// Bytes of one channel of @p type (Other: 0).
inline size_t pixelTypeBytes(PixelType type) {
    switch (type) {
        case PixelType::UInt8:
            return 1;
        case PixelType::UInt16:
        case PixelType::Half:
            return 2;
        case PixelType::Float:
            return 4;
        case PixelType::Double:
            return 8;
        default:
            return 0;
    }
}

/// What an image file says about itself (OpenImageIO's ImageSpec, subimage 0, MIP level 0).
/// The data window is (x, y, width, height), the display window (fullX, fullY, fullWidth,
/// fullHeight), both in pixels.
struct ImageInfo {
    int width = 0, height = 0, depth = 1, channels = 0;
    int x = 0, y = 0;
    int fullX = 0, fullY = 0, fullWidth = 0, fullHeight = 0;
    PixelType type = PixelType::Other;  ///< the file's channel type
    size_t channelBytes = 0;            ///< bytes of one channel in the file
    std::string formatName;             ///< the reader's name: "png", "openexr", ...
};

/// An open image file (or image in memory).
class ImageReader {
public:
    virtual ~ImageReader() = default;
    virtual const ImageInfo& info() const = 0;
    /// Reads the whole image, channels [0, @p channels), converted to @p type, rows top to
    /// bottom, into @p pixels (width * height * channels values). False (and error()) on failure.
    virtual bool read(int channels, PixelType type, void* pixels) = 0;
    /// The reader's last error, one line (may be empty).
    virtual std::string error() = 0;
};

/// One item of an image's metadata: a text, an int, or one or more floats (OpenImageIO's
/// attribute of type string, int, float or float[n]).
struct ImageAttribute {
    enum class Kind { Text, Int, Floats };
    std::string name;
    Kind kind = Kind::Text;
    std::string text;
    int integer = 0;
    std::vector<float> floats;

    ImageAttribute(std::string n, std::string value)
        : name(std::move(n)), kind(Kind::Text), text(std::move(value)) {}
    ImageAttribute(std::string n, const char* value)
        : ImageAttribute(std::move(n), std::string(value)) {}
    ImageAttribute(std::string n, int value)
        : name(std::move(n)), kind(Kind::Int), integer(value) {}
    ImageAttribute(std::string n, std::vector<float> values)
        : name(std::move(n)), kind(Kind::Floats), floats(std::move(values)) {}
};

/// An image to encode: its size, the channel type the file stores, and metadata.
struct ImageEncoding {
    int width = 0, height = 0, channels = 0;
    PixelType fileType = PixelType::UInt8;
    /// Channel names (empty: the writer's defaults, R G B A) and the alpha channel (-1: the
    /// default).
    std::vector<std::string> channelNames;
    int alphaChannel = -1;
    /// Metadata ("ImageDescription", "oiio:ColorSpace", "compression", ...), set in this order.
    std::vector<ImageAttribute> attributes;
};

class ImageCodec {
public:
    virtual ~ImageCodec() = default;
    /// Opens the image file @p path or, when @p memory is given, the image in those bytes
    /// (@p path then only names it and its extension picks the reader). On failure: nullptr,
    /// and @p error holds the reader's message (one line, may be empty).
    virtual std::unique_ptr<ImageReader> open(const std::string& path, const std::string* memory,
                                              std::string& error) const = 0;
    /// Encodes @p pixels (of @p pixelType, laid out as @p encoding says, rows top to bottom) in
    /// the format of @p path's extension into @p bytes; nothing is written to disk. False (and
    /// @p error) when the format has no writer or the encoding fails.
    virtual bool encode(const std::string& path, const ImageEncoding& encoding, PixelType pixelType,
                        const void* pixels, std::vector<unsigned char>& bytes,
                        std::string& error) const = 0;
};

/// The codec, its module loaded on the first call (thread safe). Throws Error naming the paths it
/// tried when the module cannot be loaded (an installation without it, or of another version).
const ImageCodec& imageCodec();

/// Whether the module is loaded in this process (for the tests of its being loaded lazily).
bool imageCodecLoaded();

}  // namespace vdb_bake

/// The module's one entry point, `extern "C" const vdb_bake::ImageCodec* ENTRY()`, looked up by
/// name. The number is the interface's version: change it with any change to the classes above,
/// so a module of another build is refused, not called.
#define VDB_BAKE_IMAGE_CODEC_ENTRY vdb_bake_image_codec_v1
