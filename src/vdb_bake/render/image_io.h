// Writing and reading images through OpenImageIO (util/image_codec.h, loaded on first use). The
// format follows the extension: `.exr` stores linear float (or half) RGB, `.png` 8-bit sRGB.
// Writes are atomic (temporary file + rename): OIIO encodes into memory (an IOProxy) and the
// bytes are written with every write checked, because OIIO's own file writers do not report a
// full disk for every format (a PNG came out as an empty file, with success).
#pragma once

#include <string>
#include <vector>

#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/image_codec.h"
#include "vdb_bake/util/interrupt.h"

namespace vdb_bake {

struct Image {
    int width = 0, height = 0;
    std::vector<float> rgb;  ///< linear RGB, row-major, top row first
};

/// Throws UsageError for an extension other than .png/.exr, InputError when the file cannot be
/// written or (@p half) a pixel is beyond a half float.
void writeImage(const Image& image, const std::string& path, bool half = false,
                const Interrupter* interrupter = nullptr, OutputGroup* group = nullptr);
/// Encodes @p pixels (of type @p pixelType, laid out as @p encoding says) in the format of
/// @p path's extension and writes the file atomically (see the top of this file). InputError.
void writeEncodedImage(const std::string& path, const ImageEncoding& encoding, PixelType pixelType,
                       const void* pixels, const Interrupter* interrupter = nullptr,
                       OutputGroup* group = nullptr);
/// Reads any OIIO image as float RGB (linearised when it is sRGB 8-bit). Throws InputError.
Image readImage(const std::string& path);
/// Throws UsageError unless the path ends in .png or .exr (any letter case).
void checkImageExtension(const std::string& path);

/// 8-bit sRGB encoding of a linear value (clamped to [0, 1]).
unsigned char linearToSrgb8(float v);

}  // namespace vdb_bake
