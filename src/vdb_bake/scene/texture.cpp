#include "vdb_bake/scene/texture.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/fmath.h>
#include <OpenImageIO/half.h>
#include <OpenImageIO/imageio.h>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

namespace OIIO = OIIO_NAMESPACE;

TextureRef textureFile(const std::string& file, const std::string& where) {
    namespace fs = std::filesystem;
    TextureRef ref;
    ref.file = file;
    std::error_code ec;
    if (!fs::exists(file, ec)) throw InputError(where + "missing texture file " + file);
    if (!fs::is_regular_file(file, ec))
        throw InputError(where + "texture " + file + " is not a regular file");
    std::ifstream in(file, std::ios::binary);
    if (!in) throw InputError(where + "cannot open texture file " + file);
    // hashBytes' FNV-1a (scene.cpp) over the file in 1 MiB pieces: a large image is not held
    // in memory to be hashed (it was, before the --memory-limit check of the decoded size).
    uint64_t h = 1469598103934665603ull;
    std::vector<char> buf(size_t(1) << 20);
    while (in) {
        in.read(buf.data(), std::streamsize(buf.size()));
        const size_t n = size_t(in.gcount());
        for (size_t i = 0; i < n; ++i) {
            h ^= static_cast<unsigned char>(buf[i]);
            h *= 1099511628211ull;
        }
        if (n == 0) break;
    }
    if (in.bad()) throw InputError(where + "cannot read texture file " + file);
    ref.contentHash = h;
    return ref;
}

float srgbToLinear(float c) {
    if (c <= 0.04045f) return c / 12.92f;
    return std::pow((c + 0.055f) / 1.055f, 2.4f);
}

namespace {

// OIIO's message without its trailing newline, or a fallback.
std::string oiioError(const std::string& e) {
    std::string s = e;
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    const size_t nl = s.find('\n');
    if (nl != std::string::npos) s = s.substr(0, nl);
    return s.empty() ? "unknown OpenImageIO error" : s;
}

std::string where(const Material& m) {
    return m.albedoTexture.file + ": texture of material '" + m.name + "': ";
}

// The channel type an image is kept in: its own for the types OIIO's ImageCache keeps natively
// (8-bit, 16-bit, half, float), float for the others (as the cache converts them).
OIIO::TypeDesc keptType(const OIIO::ImageSpec& spec) {
    const auto base = OIIO::TypeDesc::BASETYPE(spec.format.basetype);
    if (base == OIIO::TypeDesc::UINT8 || base == OIIO::TypeDesc::UINT16 || base == OIIO::TypeDesc::HALF)
        return OIIO::TypeDesc(base);
    return OIIO::TypeDesc::FLOAT;
}

// An opened image: the reader and, for an embedded image, the memory it reads from.
struct OpenImage {
    std::unique_ptr<OIIO::Filesystem::IOMemReader> proxy;
    std::unique_ptr<OIIO::ImageInput> in;
    TextureHeader header;
    bool srgb = true;
    // Overscan or crop (data window != display window): OIIO's st remap.
    bool fullRange = true;
    float sscale = 1.f, soffset = 0.f, tscale = 1.f, toffset = 0.f;
    int x = 0, y = 0;
};

// PNG's IHDR interlace method byte (offset 28): libpng's Adam7 is decoded whole by OIIO.
bool interlacedPng(const TextureRef& ref) {
    std::string head;
    if (ref.embedded) {
        head = ref.embedded->substr(0, 29);
    } else {
        std::ifstream in(ref.file, std::ios::binary);
        head.assign(29, '\0');
        in.read(head.data(), 29);
        head.resize(size_t(in.gcount()));
    }
    return head.size() == 29 && head.compare(1, 3, "PNG") == 0 && head[28] != 0;
}

OpenImage openImage(const Material& m) {
    const TextureRef& ref = m.albedoTexture;
    OpenImage im;
    if (ref.embedded)
        im.proxy = std::make_unique<OIIO::Filesystem::IOMemReader>(ref.embedded->data(),
                                                                   ref.embedded->size());
    im.in = OIIO::ImageInput::open(ref.file, nullptr, im.proxy.get());
    if (!im.in)
        throw InputError(where(m) + (ref.embedded ? "cannot read the embedded image: "
                                                  : "cannot read the image: ") +
                         oiioError(OIIO::geterror()));
    const OIIO::ImageSpec& spec = im.in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.depth != 1 || spec.nchannels < 1)
        throw InputError(where(m) + "not a 2D image");
    TextureHeader& h = im.header;
    h.file = ref.file;
    h.width = spec.width;
    h.height = spec.height;
    h.channels = spec.nchannels;
    h.keptChannels = spec.nchannels < 3 ? 1 : 3;  // grey (+ alpha): channel 0 for R, G and B
    h.keptChannelBytes = keptType(spec).size();
    h.fileChannelBytes = spec.format.size();
    h.readsWhole = std::string(im.in->format_name()) == "png" && interlacedPng(ref);
    const auto base = OIIO::TypeDesc::BASETYPE(spec.format.basetype);
    im.srgb = !(base == OIIO::TypeDesc::FLOAT || base == OIIO::TypeDesc::HALF ||
                base == OIIO::TypeDesc::DOUBLE);
    im.x = spec.x;
    im.y = spec.y;
    im.fullRange = spec.x == spec.full_x && spec.y == spec.full_y && spec.width == spec.full_width &&
                   spec.height == spec.full_height;
    if (!im.fullRange) {
        im.sscale = float(spec.full_width) / float(spec.width);
        im.soffset = float(spec.full_x - spec.x) / float(spec.width);
        im.tscale = float(spec.full_height) / float(spec.height);
        im.toffset = float(spec.full_y - spec.y) / float(spec.height);
    }
    return im;
}

// Texel value as OIIO's TextureSystem converts it (texturesys.cpp: uchar2float4, ushort2float4).
inline float channelValue(const unsigned char* p, OIIO::TypeDesc::BASETYPE type) {
    switch (type) {
        case OIIO::TypeDesc::UINT8: return float(*p) * (1.0f / 255.0f);
        case OIIO::TypeDesc::UINT16: {
            uint16_t v;
            std::memcpy(&v, p, 2);
            return float(v) * (1.0f / 65535.0f);
        }
        case OIIO::TypeDesc::HALF: {
            half v;
            std::memcpy(&v, p, 2);
            return float(v);
        }
        default: {
            float v;
            std::memcpy(&v, p, 4);
            return v;
        }
    }
}

// Texel coordinate along one axis as OIIO 2.4's TextureSystem finds it for closest filtering
// without MIP levels (texturesys.cpp sample_closest, texture_pvt.h st_to_texel), wrapped into the
// data window [origin, origin + size) with OIIO's own wrap functions. Coordinates beyond +-1e9
// texels (which OIIO would overflow an int with) are clamped there first.
inline int texelIndex(float s, int origin, int size, TextureRef::Wrap wrap) {
    float f = s * float(size) + float(origin) - 0.5f;
    if (!(std::abs(f) < 1e9f)) f = std::isnan(f) ? 0.f : std::copysign(1e9f, f);
    int i = 0;
    const float frac = OIIO::floorfrac(f, &i);
    if (frac > 0.5f) ++i;
    switch (wrap) {
        case TextureRef::Wrap::Clamp: OIIO::wrap_clamp(i, origin, size); break;
        case TextureRef::Wrap::Mirror: OIIO::wrap_mirror(i, origin, size); break;
        default: OIIO::wrap_periodic(i, origin, size); break;
    }
    return i;
}

}  // namespace

uint64_t TextureHeader::keptBytes() const {
    return uint64_t(width) * uint64_t(height) * uint64_t(keptChannels) * uint64_t(keptChannelBytes);
}

uint64_t TextureHeader::fileRowBytes() const {
    return uint64_t(width) * uint64_t(channels) * uint64_t(fileChannelBytes);
}

std::vector<TextureHeader> readTextureHeaders(const Scene& scene) {
    std::vector<TextureHeader> out;
    std::set<std::string> seen;
    for (const Material& m : scene.materials)
        if (m.isTextured() && seen.insert(m.albedoTexture.file).second)
            out.push_back(openImage(m).header);
    return out;
}

// Not in an anonymous namespace: SceneTextures::Impl holds these (GCC's -Wsubobject-linkage in a
// unity build, where this file is included into another).
namespace texture_detail {

// A decoded image.
struct TextureEntry {
    std::vector<unsigned char> pixels;  // rows top to bottom, keptChannels per pixel
    OIIO::TypeDesc::BASETYPE type = OIIO::TypeDesc::UINT8;
    size_t channelBytes = 1;
    int channels = 3;  // kept: 3, or 1 for grey
    int width = 0, height = 0, x = 0, y = 0;
    bool srgb = true;
    bool fullRange = true;
    float sscale = 1.f, soffset = 0.f, tscale = 1.f, toffset = 0.f;
    glm::vec3 mean{0.f};
    glm::vec3 max{0.f};  // largest linear texel per channel
    std::string file;
};

}  // namespace texture_detail
using texture_detail::TextureEntry;

struct SceneTextures::Impl {
    using Entry = TextureEntry;
    struct PerMaterial {
        int entry = -1;
        TextureRef::Wrap wrapS = TextureRef::Wrap::Repeat, wrapT = TextureRef::Wrap::Repeat;
    };
    std::vector<Entry> entries;
    std::vector<PerMaterial> materials;
};

namespace {

// Decodes @p im into @p e and checks its texels (finite, >= 0), with their mean and maximum.
void decode(OpenImage& im, const Material& m, TextureEntry& e) {
    const TextureHeader& h = im.header;
    const OIIO::TypeDesc type = keptType(im.in->spec());
    e.file = h.file;
    e.type = OIIO::TypeDesc::BASETYPE(type.basetype);
    e.channelBytes = type.size();
    e.channels = h.keptChannels;
    e.width = h.width;
    e.height = h.height;
    e.x = im.x;
    e.y = im.y;
    e.srgb = im.srgb;
    e.fullRange = im.fullRange;
    e.sscale = im.sscale;
    e.soffset = im.soffset;
    e.tscale = im.tscale;
    e.toffset = im.toffset;
    e.pixels.resize(size_t(h.keptBytes()));
    if (!im.in->read_image(0, 0, 0, e.channels, type, e.pixels.data()))
        throw InputError(where(m) + "cannot read the pixels: " + oiioError(im.in->geterror()));
    im.in->close();
    // Every texel once: the mean (every pixel weighs the same), the maximum, and the check.
    const size_t pixel = e.channelBytes * size_t(e.channels);
    glm::dvec3 sum(0.0);
    glm::vec3 max(0.f);
    for (int yy = 0; yy < e.height; ++yy)
        for (int xx = 0; xx < e.width; ++xx) {
            const unsigned char* p = e.pixels.data() + (size_t(yy) * size_t(e.width) + size_t(xx)) * pixel;
            for (int k = 0; k < 3; ++k) {
                const int c = std::min(k, e.channels - 1);
                const float raw = channelValue(p + size_t(c) * e.channelBytes, e.type);
                if (!std::isfinite(raw) || raw < 0.f) {
                    std::ostringstream msg;
                    msg << where(m) << "texel (" << xx << ", " << yy << ") channel " << c << " is " << raw
                        << "; texels must be finite and >= 0";
                    throw InputError(msg.str());
                }
                const float lin = e.srgb ? srgbToLinear(raw) : raw;
                sum[k] += lin;
                max[k] = std::max(max[k], lin);
            }
        }
    e.mean = glm::vec3(sum / (double(e.width) * double(e.height)));
    e.max = max;
}

}  // namespace

SceneTextures::SceneTextures(const Scene& scene, const TextureBudgetCheck& beforeDecoding)
    : mImpl(std::make_unique<Impl>()) {
    Impl& im = *mImpl;
    // Every header first (the budget is checked before any pixel is decoded).
    std::map<std::string, int> byFile;
    std::vector<OpenImage> images;
    std::vector<size_t> firstMaterial;
    for (size_t mi = 0; mi < scene.materials.size(); ++mi) {
        const Material& m = scene.materials[mi];
        if (!m.isTextured() || byFile.count(m.albedoTexture.file)) continue;
        byFile.emplace(m.albedoTexture.file, int(images.size()));
        images.push_back(openImage(m));
        images.back().in.reset();  // one open file at a time, however many textures
        images.back().proxy.reset();
        firstMaterial.push_back(mi);
    }
    if (beforeDecoding) {
        std::vector<TextureHeader> headers;
        for (const OpenImage& o : images) headers.push_back(o.header);
        beforeDecoding(headers);
    }
    im.entries.resize(images.size());
    for (size_t i = 0; i < images.size(); ++i) {
        OpenImage again = openImage(scene.materials[firstMaterial[i]]);  // closed after its header
        decode(again, scene.materials[firstMaterial[i]], im.entries[i]);
    }
    im.materials.resize(scene.materials.size());
    for (size_t mi = 0; mi < scene.materials.size(); ++mi) {
        const Material& m = scene.materials[mi];
        if (!m.isTextured()) continue;
        Impl::PerMaterial& pm = im.materials[mi];
        pm.entry = byFile.at(m.albedoTexture.file);
        pm.wrapS = m.albedoTexture.wrapS;
        pm.wrapT = m.albedoTexture.wrapT;
        // The albedo is the material's factor times the texel: in [0, 1] as a material's is.
        const Impl::Entry& e = im.entries[size_t(pm.entry)];
        for (int k = 0; k < 3; ++k)
            if (m.albedo[k] * e.max[k] > 1.f) {
                std::ostringstream msg;
                msg << where(m) << "largest texel " << e.max[k] << " (channel " << "RGB"[k]
                    << ") times the material's albedo " << m.albedo[k]
                    << " is above 1; an albedo must be in [0, 1] (scale the image, or lower the "
                       "material's albedo factor)";
                throw InputError(msg.str());
            }
    }
}

SceneTextures::~SceneTextures() = default;

glm::vec3 SceneTextures::lookup(uint32_t material, float s, float t) const {
    const Impl::PerMaterial& pm = mImpl->materials[material];
    VDB_BAKE_CHECK(pm.entry >= 0, "texture lookup on an untextured material");
    const Impl::Entry& e = mImpl->entries[size_t(pm.entry)];
    if (!e.fullRange) {  // OIIO's remap for overscan or crop
        s = s * e.sscale + e.soffset;
        t = t * e.tscale + e.toffset;
    }
    const int i = texelIndex(s, e.x, e.width, pm.wrapS) - e.x;
    const int j = texelIndex(t, e.y, e.height, pm.wrapT) - e.y;
    const unsigned char* p =
        e.pixels.data() + (size_t(j) * size_t(e.width) + size_t(i)) * e.channelBytes * size_t(e.channels);
    float rgb[3] = {0.f, 0.f, 0.f};
    for (int k = 0; k < e.channels; ++k) rgb[k] = channelValue(p + size_t(k) * e.channelBytes, e.type);
    if (e.channels == 1) rgb[1] = rgb[2] = rgb[0];
    if (e.srgb)
        for (float& c : rgb) c = srgbToLinear(c);
    return {rgb[0], rgb[1], rgb[2]};
}

glm::vec3 SceneTextures::mean(uint32_t material) const {
    const Impl::PerMaterial& pm = mImpl->materials[material];
    VDB_BAKE_CHECK(pm.entry >= 0, "texture mean of an untextured material");
    return mImpl->entries[size_t(pm.entry)].mean;
}

size_t SceneTextures::decodedBytes() const {
    size_t n = 0;
    for (const auto& e : mImpl->entries) n += e.pixels.size();
    return n;
}

void openSceneTextures(Scene& scene, const TextureBudgetCheck& beforeDecoding) {
    bool any = false;
    for (const Material& m : scene.materials) any = any || m.isTextured();
    if (!any) {
        scene.triangleUV.clear();
        scene.triangleUV.shrink_to_fit();
        scene.textures = nullptr;
        return;
    }
    for (size_t t = 0; t < scene.triangleCount(); ++t) {
        const Material& m = scene.materials[scene.triangleMaterial[t]];
        if (!m.isTextured()) continue;
        if (t >= scene.triangleUV.size() || std::isnan(scene.triangleUV[t][0].x))
            throw InputError(m.albedoTexture.file + ": texture of material '" + m.name +
                             "' is on a mesh without texture coordinates (UVs)" +
                             (scene.sourcePath.empty() ? "" : " in " + scene.sourcePath));
    }
    scene.textures = std::make_shared<const SceneTextures>(scene, beforeDecoding);
}

glm::vec3 texturedAlbedo(const Scene& scene, uint32_t tri, float u, float v) {
    VDB_BAKE_CHECK(scene.textures && tri < scene.triangleUV.size(),
                   "textured scene without openSceneTextures");
    const uint32_t mi = scene.triangleMaterial[tri];
    const std::array<glm::vec2, 3>& uv = scene.triangleUV[tri];
    const float w = 1.f - u - v;
    const float s = w * uv[0].x + u * uv[1].x + v * uv[2].x;
    const float tv = w * uv[0].y + u * uv[1].y + v * uv[2].y;
    return scene.materials[mi].albedo * scene.textures->lookup(mi, s, 1.f - tv);
}

glm::vec3 meanAlbedo(const Scene& scene, uint32_t material) {
    const Material& m = scene.materials[material];
    if (!m.isTextured()) return m.albedo;
    VDB_BAKE_CHECK(scene.textures != nullptr, "textured scene without openSceneTextures");
    return m.albedo * scene.textures->mean(material);
}

}  // namespace vdb_bake
