#include "vdb_bake/render/image_io.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include "vdb_bake/util/atomic_file.h"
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
        throw UsageError(path + ": output images are .png (8-bit sRGB) or .exr (linear float), not '" +
                         std::filesystem::path(path).extension().string() + "'");
}

void writeOiioImage(const std::string& path, const OIIO::ImageSpec& spec, OIIO::TypeDesc pixelType,
                    const void* pixels, const Interrupter* interrupter, OutputGroup* group) {
    std::vector<unsigned char> bytes;
    {
        OIIO::Filesystem::IOVecOutput proxy(bytes);
        auto out = OIIO::ImageOutput::create(path, &proxy);
        if (!out) throw InputError(path + ": cannot create image writer");
        if (!out->supports("ioproxy"))
            throw InputError(path + ": the image writer for this format cannot write to memory");
        bool ok = out->open(path, spec) && out->write_image(pixelType, pixels);
        ok = out->close() && ok;
        if (!ok) throw InputError(path + ": cannot write image: " + out->geterror());
    }
    writeFileAtomic(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()),
                    interrupter, group);
}

void writeImage(const Image& image, const std::string& path, bool half,
                const Interrupter* interrupter, OutputGroup* group) {
    checkImageExtension(path);
    const bool exr = isExr(path);
    OIIO::ImageSpec spec(image.width, image.height, 3,
                         exr ? (half ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::FLOAT)
                             : OIIO::TypeDesc::UINT8);
    if (exr) {
        writeOiioImage(path, spec, OIIO::TypeDesc::FLOAT, image.rgb.data(), interrupter, group);
        return;
    }
    std::vector<unsigned char> px(image.rgb.size());
    for (size_t i = 0; i < px.size(); ++i) px[i] = linearToSrgb8(image.rgb[i]);
    writeOiioImage(path, spec, OIIO::TypeDesc::UINT8, px.data(), interrupter, group);
}

Image readImage(const std::string& path) {
    auto in = OIIO::ImageInput::open(path);
    if (!in) throw InputError(path + ": cannot read image: " + OIIO::geterror());
    const OIIO::ImageSpec& spec = in->spec();
    Image img;
    img.width = spec.width;
    img.height = spec.height;
    std::vector<float> all(size_t(spec.width) * spec.height * spec.nchannels);
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, all.data()))
        throw InputError(path + ": cannot read image: " + in->geterror());
    const bool srgb = spec.format == OIIO::TypeDesc::UINT8;
    img.rgb.resize(size_t(spec.width) * spec.height * 3);
    for (size_t p = 0; p < size_t(spec.width) * spec.height; ++p)
        for (int c = 0; c < 3; ++c) {
            float v = all[p * spec.nchannels + std::min(c, spec.nchannels - 1)];
            if (srgb) v = v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
            img.rgb[p * 3 + c] = v;
        }
    in->close();
    return img;
}

}  // namespace vdb_bake
