// Writing and reading images through OpenImageIO. The format follows the extension: `.exr`
// stores linear float (or half) RGB, `.png` 8-bit sRGB; other OIIO formats get 8-bit sRGB too.
// Writes are atomic (temporary file + rename).
#pragma once

#include <string>
#include <vector>

#include "vdb_bake/util/interrupt.h"

namespace vdb_bake {

struct Image {
    int width = 0, height = 0;
    std::vector<float> rgb;  ///< linear RGB, row-major, top row first
};

/// Throws InputError when the extension has no OIIO writer or the file cannot be written.
void writeImage(const Image& image, const std::string& path, bool half = false,
                const Interrupter* interrupter = nullptr);
/// Reads any OIIO image as float RGB (linearised when it is sRGB 8-bit). Throws InputError.
Image readImage(const std::string& path);
/// Throws UsageError when OIIO has no writer for the path's extension.
void checkImageExtension(const std::string& path);

/// 8-bit sRGB encoding of a linear value (clamped to [0, 1]).
unsigned char linearToSrgb8(float v);

}  // namespace vdb_bake
