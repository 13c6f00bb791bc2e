#include "vdb_bake/render/image_io.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/constants.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {

unsigned char linearToSrgb8(float v) {
    v = std::clamp(v, 0.f, 1.f);
    const float s = v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.f / 2.4f) - 0.055f;
    return (unsigned char)std::lround(s * 255.f);
}

namespace {
bool isExr(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    return ext == ".exr";
}
}  // namespace

void checkImageExtension(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    if (ext.empty()) throw UsageError(path + ": output image needs an extension (.exr or .png)");
    // Only these two are written as what they are: every other format OIIO writes got the PNG's
    // 8-bit sRGB pixels, which for a linear float format (.hdr, .pfm, a float .tif) is silently
    // the wrong image, clamped at 1.
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext != ".exr" && ext != ".png")
        throw UsageError(path +
                         ": output images are .png (8-bit sRGB) or .exr (linear float), not '" +
                         std::filesystem::path(path).extension().string() + "'");
}

void writeEncodedImage(const std::string& path, const ImageEncoding& encoding, PixelType pixelType,
                       const void* pixels, const Interrupter* interrupter, OutputGroup* group) {
    std::vector<unsigned char> bytes;
    std::string error;
    if (!imageCodec().encode(path, encoding, pixelType, pixels, bytes, error))
        throw InputError(path + ": " + error);
    writeFileAtomic(path,
                    std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()),
                    interrupter, group);
}

void writeImage(const Image& image, const std::string& path, bool half,
                const Interrupter* interrupter, OutputGroup* group) {
    checkImageExtension(path);
    const bool exr = isExr(path);
    ImageEncoding enc;
    enc.width = image.width;
    enc.height = image.height;
    enc.channels = 3;
    enc.fileType = exr ? (half ? PixelType::Half : PixelType::Float) : PixelType::UInt8;
    if (exr && half) {
        // As `bake --half` refuses a grid beyond half precision (vdbio/cache_io.cpp): OIIO would
        // write such a pixel as Inf, a silently wrong image.
        for (size_t i = 0; i < image.rgb.size(); ++i)
            if (!(std::abs(image.rgb[i]) <= kHalfMax)) {
                const size_t p = i / 3;
                char buf[160];
                std::snprintf(buf, sizeof buf,
                              ": " VDB_OPT("half") ": pixel (%zu, %zu) holds %.9g, beyond half "
                              "precision's 65504; write it without " VDB_OPT("half"),
                              p % size_t(image.width), p / size_t(image.width),
                              double(image.rgb[i]));
                throw InputError(path + buf);
            }
        float m = 0.f;
        for (float v : image.rgb) m = std::max(m, std::abs(v));
        if (m > 0.f && m < kHalfMinNormal) {
            char buf[200];
            std::snprintf(buf, sizeof buf,
                          ": " VDB_OPT("half") ": the brightest pixel holds %.9g, below half "
                          "precision's smallest normal number 6.1e-05 (it would be stored with "
                          "fewer digits, or as 0); write it without " VDB_OPT("half"),
                          double(m));
            throw InputError(path + buf);
        }
    }
    if (exr) {
        writeEncodedImage(path, enc, PixelType::Float, image.rgb.data(), interrupter, group);
        return;
    }
    std::vector<unsigned char> px(image.rgb.size());
    for (size_t i = 0; i < px.size(); ++i) px[i] = linearToSrgb8(image.rgb[i]);
    writeEncodedImage(path, enc, PixelType::UInt8, px.data(), interrupter, group);
}

Image readImage(const std::string& path) {
    std::string error;
    std::unique_ptr<ImageReader> in = imageCodec().open(path, nullptr, error);
    if (!in) throw InputError(path + ": cannot read image: " + error);
    const ImageInfo& info = in->info();
    Image img;
    img.width = info.width;
    img.height = info.height;
    std::vector<float> all(size_t(info.width) * info.height * info.channels);
    if (!in->read(info.channels, PixelType::Float, all.data()))
        throw InputError(path + ": cannot read image: " + in->error());
    const bool srgb = info.type == PixelType::UInt8;
    img.rgb.resize(size_t(info.width) * info.height * 3);
    for (size_t p = 0; p < size_t(info.width) * info.height; ++p)
        for (int c = 0; c < 3; ++c) {
            float v = all[p * info.channels + std::min(c, info.channels - 1)];
            if (srgb) v = v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
            img.rgb[p * 3 + c] = v;
        }
    return img;
}

}  // namespace vdb_bake
