#include "vdb_bake/scene/texture.h"

#include <algorithm>
#include <array>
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

#include <Imath/half.h>

#include "vdb_bake/util/error.h"
#include "vdb_bake/util/image_codec.h"

namespace vdb_bake {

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

const TextureRef& slotRef(const Material& m, TextureSlot slot) {
    switch (slot) {
        case TextureSlot::BaseColour:
            return m.albedoTexture;
        case TextureSlot::MetallicRoughness:
            return m.metallicRoughnessTexture;
        case TextureSlot::Emission:
            break;
    }
    return m.emissionTexture;
}

// Whether material @p m reads its texture of @p slot (a Lambert material's metallic-roughness map
// cannot change how it scatters: Material::metallicRoughnessTexture).
bool readsSlot(const Material& m, TextureSlot slot) {
    switch (slot) {
        case TextureSlot::BaseColour:
            return m.isTextured();
        case TextureSlot::MetallicRoughness:
            return m.hasMetallicRoughnessMap();
        case TextureSlot::Emission:
            break;
    }
    return m.hasEmissionMap();
}

// Whether an integer image in @p slot is sRGB-encoded (a colour), else data.
bool srgbSlot(TextureSlot slot) {
    return slot != TextureSlot::MetallicRoughness;
}

constexpr TextureSlot kSlots[] = {TextureSlot::BaseColour, TextureSlot::MetallicRoughness,
                                  TextureSlot::Emission};

std::string where(const Material& m, TextureSlot slot) {
    const char* what = slot == TextureSlot::BaseColour ? ": texture of material '"
                       : slot == TextureSlot::MetallicRoughness
                           ? ": metallicRoughnessTexture of material '"
                           : ": emission texture of material '";
    return slotRef(m, slot).file + what + m.name + "': ";
}

// The channel type an image is kept in: its own for the types OIIO's ImageCache keeps natively
// (8-bit, 16-bit, half, float), float for the others (as the cache converts them).
PixelType keptType(const ImageInfo& info) {
    if (info.type == PixelType::UInt8 || info.type == PixelType::UInt16 ||
        info.type == PixelType::Half)
        return info.type;
    return PixelType::Float;
}

// An opened image (the reader holds, for an embedded image, the memory it reads from).
struct OpenImage {
    std::unique_ptr<ImageReader> in;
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

OpenImage openImage(const Material& m, TextureSlot slot) {
    const TextureRef& ref = slotRef(m, slot);
    const std::string context = where(m, slot);
    OpenImage im;
    std::string error;
    im.in = imageCodec().open(ref.file, ref.embedded ? &*ref.embedded : nullptr, error);
    if (!im.in)
        throw InputError(
            context +
            (ref.embedded ? "cannot read the embedded image: " : "cannot read the image: ") +
            oiioError(error));
    const ImageInfo& spec = im.in->info();
    if (spec.width <= 0 || spec.height <= 0 || spec.depth != 1 || spec.channels < 1)
        throw InputError(context + "not a 2D image");
    TextureHeader& h = im.header;
    h.file = ref.file;
    h.width = spec.width;
    h.height = spec.height;
    h.channels = spec.channels;
    h.keptChannels = spec.channels < 3 ? 1 : 3;  // grey (+ alpha): channel 0 for R, G and B
    h.keptChannelBytes = pixelTypeBytes(keptType(spec));
    h.fileChannelBytes = spec.channelBytes;
    h.readsWhole = spec.formatName == "png" && interlacedPng(ref);
    im.srgb = !(spec.type == PixelType::Float || spec.type == PixelType::Half ||
                spec.type == PixelType::Double);
    im.x = spec.x;
    im.y = spec.y;
    im.fullRange = spec.x == spec.fullX && spec.y == spec.fullY && spec.width == spec.fullWidth &&
                   spec.height == spec.fullHeight;
    if (!im.fullRange) {
        im.sscale = float(spec.fullWidth) / float(spec.width);
        im.soffset = float(spec.fullX - spec.x) / float(spec.width);
        im.tscale = float(spec.fullHeight) / float(spec.height);
        im.toffset = float(spec.fullY - spec.y) / float(spec.height);
    }
    return im;
}

// Texel value as OIIO's TextureSystem converts it (texturesys.cpp: uchar2float4, ushort2float4).
inline float channelValue(const unsigned char* p, PixelType type) {
    switch (type) {
        case PixelType::UInt8:
            return float(*p) * (1.0f / 255.0f);
        case PixelType::UInt16: {
            uint16_t v;
            std::memcpy(&v, p, 2);
            return float(v) * (1.0f / 65535.0f);
        }
        case PixelType::Half: {
            Imath::half v;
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

// OpenImageIO 2.4's wrap functions (imageio.h: wrap_clamp, wrap_periodic, wrap_mirror), which
// put a texel coordinate into [origin, origin + width). They are not inline in OIIO's headers,
// and the library links no OIIO (util/image_codec.h), so they are written here; texture_test's
// TextureLookup tests hold every lookup to OIIO's TextureSystem, bit for bit.
inline void wrapClamp(int& coord, int origin, int width) {
    if (coord < origin)
        coord = origin;
    else if (coord >= origin + width)
        coord = origin + width - 1;
}
inline void wrapPeriodic(int& coord, int origin, int width) {
    coord -= origin;
    coord %= width;
    if (coord < 0) coord += width;
    coord += origin;
}
inline void wrapMirror(int& coord, int origin, int width) {
    coord -= origin;
    if (coord < 0) coord = -coord - 1;
    const int iter = coord / width;  // which repetition of the pattern; odd ones are flipped
    coord -= iter * width;
    if (iter & 1) coord = width - 1 - coord;
    coord += origin;
}

// Texel coordinate along one axis as OIIO 2.4's TextureSystem finds it for closest filtering
// without MIP levels (texturesys.cpp sample_closest, texture_pvt.h st_to_texel: fmath.h's
// floorfrac, then the wrap), in the data window [origin, origin + size). Coordinates beyond
// +-1e9 texels (which OIIO would overflow an int with) are clamped there first.
inline int texelIndex(float s, int origin, int size, TextureRef::Wrap wrap) {
    float f = s * float(size) + float(origin) - 0.5f;
    if (!(std::abs(f) < 1e9f)) f = std::isnan(f) ? 0.f : std::copysign(1e9f, f);
    const float whole = std::floor(f);
    int i = int(whole);
    if (f - whole > 0.5f) ++i;
    switch (wrap) {
        case TextureRef::Wrap::Clamp:
            wrapClamp(i, origin, size);
            break;
        case TextureRef::Wrap::Mirror:
            wrapMirror(i, origin, size);
            break;
        default:
            wrapPeriodic(i, origin, size);
            break;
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
        for (TextureSlot slot : kSlots)
            if (readsSlot(m, slot) && seen.insert(slotRef(m, slot).file).second)
                out.push_back(openImage(m, slot).header);
    return out;
}

// Not in an anonymous namespace: SceneTextures::Impl holds these (GCC's -Wsubobject-linkage in a
// unity build, where this file is included into another).
namespace texture_detail {

// A decoded image.
struct TextureEntry {
    std::vector<unsigned char> pixels;  // rows top to bottom, keptChannels per pixel
    PixelType type = PixelType::UInt8;
    size_t channelBytes = 1;
    int channels = 3;  // kept: 3, or 1 for grey
    int width = 0, height = 0, x = 0, y = 0;
    bool srgb = true;
    bool fullRange = true;
    float sscale = 1.f, soffset = 0.f, tscale = 1.f, toffset = 0.f;
    glm::vec3 mean{0.f};
    glm::vec3 max{0.f};  // largest linear texel per channel
    // Largest texel per channel as data (no sRGB decode: a metallic-roughness map), and where.
    glm::vec3 dataMax{0.f};
    std::array<std::array<int, 2>, 3> dataMaxAt{};
    std::string file;
};

}  // namespace texture_detail
using texture_detail::TextureEntry;

struct SceneTextures::Impl {
    using Entry = TextureEntry;
    struct Slot {
        int entry = -1;
        TextureRef::Wrap wrapS = TextureRef::Wrap::Repeat, wrapT = TextureRef::Wrap::Repeat;
    };
    // One file is decoded once, whichever slots read it: the sRGB decode is the lookup's, by slot.
    struct PerMaterial {
        Slot slots[3];  // by TextureSlot
    };
    std::vector<Entry> entries;
    std::vector<PerMaterial> materials;
};

namespace {

// Decodes @p im into @p e and checks its texels (finite, >= 0), with their mean and maximum.
void decode(OpenImage& im, const std::string& context, TextureEntry& e) {
    const TextureHeader& h = im.header;
    const PixelType type = keptType(im.in->info());
    e.file = h.file;
    e.type = type;
    e.channelBytes = pixelTypeBytes(type);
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
    if (!im.in->read(e.channels, type, e.pixels.data()))
        throw InputError(context + "cannot read the pixels: " + oiioError(im.in->error()));
    im.in.reset();
    // Every texel once: the mean (every pixel weighs the same), the maximum, and the check.
    const size_t pixel = e.channelBytes * size_t(e.channels);
    glm::dvec3 sum(0.0);
    glm::vec3 max(0.f), dataMax(0.f);
    for (int yy = 0; yy < e.height; ++yy)
        for (int xx = 0; xx < e.width; ++xx) {
            const unsigned char* p =
                e.pixels.data() + (size_t(yy) * size_t(e.width) + size_t(xx)) * pixel;
            for (int k = 0; k < 3; ++k) {
                const int c = std::min(k, e.channels - 1);
                const float raw = channelValue(p + size_t(c) * e.channelBytes, e.type);
                if (!std::isfinite(raw) || raw < 0.f) {
                    std::ostringstream msg;
                    msg << context << "texel (" << xx << ", " << yy << ") channel " << c << " is "
                        << raw << "; texels must be finite and >= 0";
                    throw InputError(msg.str());
                }
                const float lin = e.srgb ? srgbToLinear(raw) : raw;
                sum[k] += lin;
                max[k] = std::max(max[k], lin);
                if (raw > dataMax[k]) {
                    dataMax[k] = raw;
                    e.dataMaxAt[size_t(k)] = {xx, yy};
                }
            }
        }
    e.mean = glm::vec3(sum / (double(e.width) * double(e.height)));
    e.max = max;
    e.dataMax = dataMax;
}

}  // namespace

SceneTextures::SceneTextures(const Scene& scene, const TextureBudgetCheck& beforeDecoding)
    : mImpl(std::make_unique<Impl>()) {
    Impl& im = *mImpl;
    // Every header first (the budget is checked before any pixel is decoded).
    std::map<std::string, int> byFile;
    std::vector<OpenImage> images;
    std::vector<std::pair<size_t, TextureSlot>> firstUse;  // the material and slot that opened it
    for (size_t mi = 0; mi < scene.materials.size(); ++mi) {
        const Material& m = scene.materials[mi];
        for (TextureSlot slot : kSlots) {
            if (!readsSlot(m, slot) || byFile.count(slotRef(m, slot).file)) continue;
            byFile.emplace(slotRef(m, slot).file, int(images.size()));
            images.push_back(openImage(m, slot));
            images.back().in.reset();  // one open file at a time, however many textures
            firstUse.emplace_back(mi, slot);
        }
    }
    if (beforeDecoding) {
        std::vector<TextureHeader> headers;
        for (const OpenImage& o : images) headers.push_back(o.header);
        beforeDecoding(headers);
    }
    im.entries.resize(images.size());
    for (size_t i = 0; i < images.size(); ++i) {
        const Material& m = scene.materials[firstUse[i].first];
        OpenImage again = openImage(m, firstUse[i].second);  // closed after its header
        decode(again, where(m, firstUse[i].second), im.entries[i]);
    }
    im.materials.resize(scene.materials.size());
    for (size_t mi = 0; mi < scene.materials.size(); ++mi) {
        const Material& m = scene.materials[mi];
        for (TextureSlot slot : kSlots) {
            if (!readsSlot(m, slot)) continue;
            const TextureRef& ref = slotRef(m, slot);
            Impl::Slot& sl = im.materials[mi].slots[int(slot)];
            sl.entry = byFile.at(ref.file);
            sl.wrapS = ref.wrapS;
            sl.wrapT = ref.wrapT;
        }
        if (m.isTextured()) {
            // The albedo is the material's factor times the texel: in [0, 1] as a material's is.
            const Impl::Entry& e =
                im.entries[size_t(im.materials[mi].slots[int(TextureSlot::BaseColour)].entry)];
            for (int k = 0; k < 3; ++k)
                if (m.albedo[k] * e.max[k] > 1.f) {
                    std::ostringstream msg;
                    msg << where(m, TextureSlot::BaseColour) << "largest texel " << e.max[k]
                        << " (channel "
                        << "RGB"[k] << ") times the material's albedo " << m.albedo[k]
                        << " is above 1; an albedo must be in [0, 1] (scale the image, or lower "
                           "the "
                           "material's albedo factor)";
                    throw InputError(msg.str());
                }
        }
        if (m.hasMetallicRoughnessMap()) {
            // Roughness and metallic are the factors times G and B, in [0, 1] as a material's
            // are (an integer image's texels are by construction; a float image's may not be).
            const Impl::Entry& e = im.entries[size_t(
                im.materials[mi].slots[int(TextureSlot::MetallicRoughness)].entry)];
            const struct {
                int channel;
                float factor;
                const char* name;
            } checks[] = {{1, m.roughness, "roughness"}, {2, m.metallic, "metallic"}};
            for (const auto& c : checks)
                if (c.factor * e.dataMax[c.channel] > 1.f) {
                    const auto& at = e.dataMaxAt[size_t(c.channel)];
                    std::ostringstream msg;
                    msg << where(m, TextureSlot::MetallicRoughness) << "texel (" << at[0] << ", "
                        << at[1] << ") channel "
                        << "RGB"[c.channel] << " is " << e.dataMax[c.channel]
                        << ", which times the material's " << c.name << " factor " << c.factor
                        << " is above 1; " << c.name
                        << " must be in [0, 1] (scale the image, or lower "
                        << "the factor)";
                    throw InputError(msg.str());
                }
        }
        if (m.hasEmissionMap()) {
            // Emitted radiance is the factor times the texel: within a material's emission range.
            const Impl::Entry& e =
                im.entries[size_t(im.materials[mi].slots[int(TextureSlot::Emission)].entry)];
            for (int k = 0; k < 3; ++k)
                if (!(double(m.emission[k]) * double(e.max[k]) <= kMaxEmission)) {
                    std::ostringstream msg;
                    msg << where(m, TextureSlot::Emission) << "largest texel " << e.max[k]
                        << " (channel "
                        << "RGB"[k] << ") times the material's emission " << m.emission[k]
                        << " is above " << kMaxEmission
                        << " W/(sr m^2) (scale the image, or lower the emission factor)";
                    throw InputError(msg.str());
                }
        }
    }
}

SceneTextures::~SceneTextures() = default;

glm::vec3 SceneTextures::lookup(uint32_t material, float s, float t) const {
    return lookup(material, TextureSlot::BaseColour, s, t);
}

glm::vec3 SceneTextures::lookup(uint32_t material, TextureSlot slot, float s, float t) const {
    const Impl::Slot& pm = mImpl->materials[material].slots[int(slot)];
    VDB_BAKE_CHECK(pm.entry >= 0, "texture lookup on a material without that texture");
    const Impl::Entry& e = mImpl->entries[size_t(pm.entry)];
    if (!e.fullRange) {  // OIIO's remap for overscan or crop
        s = s * e.sscale + e.soffset;
        t = t * e.tscale + e.toffset;
    }
    const int i = texelIndex(s, e.x, e.width, pm.wrapS) - e.x;
    const int j = texelIndex(t, e.y, e.height, pm.wrapT) - e.y;
    const unsigned char* p = e.pixels.data() + (size_t(j) * size_t(e.width) + size_t(i)) *
                                                   e.channelBytes * size_t(e.channels);
    float rgb[3] = {0.f, 0.f, 0.f};
    for (int k = 0; k < e.channels; ++k)
        rgb[k] = channelValue(p + size_t(k) * e.channelBytes, e.type);
    if (e.channels == 1) rgb[1] = rgb[2] = rgb[0];
    // A metallic-roughness map is data: glTF stores it linear in any image type.
    if (e.srgb && srgbSlot(slot))
        for (float& c : rgb) c = srgbToLinear(c);
    return {rgb[0], rgb[1], rgb[2]};
}

glm::vec3 SceneTextures::mean(uint32_t material) const {
    const Impl::Slot& pm = mImpl->materials[material].slots[int(TextureSlot::BaseColour)];
    VDB_BAKE_CHECK(pm.entry >= 0, "texture mean of an untextured material");
    return mImpl->entries[size_t(pm.entry)].mean;
}

glm::ivec2 SceneTextures::size(uint32_t material, TextureSlot slot) const {
    const Impl::Slot& pm = mImpl->materials[material].slots[int(slot)];
    VDB_BAKE_CHECK(pm.entry >= 0, "texture size of a material without that texture");
    const Impl::Entry& e = mImpl->entries[size_t(pm.entry)];
    return {e.width, e.height};
}

size_t SceneTextures::decodedBytes() const {
    size_t n = 0;
    for (const auto& e : mImpl->entries) n += e.pixels.size();
    return n;
}

void openSceneTextures(Scene& scene, const TextureBudgetCheck& beforeDecoding) {
    bool any = false;
    for (const Material& m : scene.materials) any = any || m.readsUVs();
    if (!any) {
        scene.triangleUV.clear();
        scene.triangleUV.shrink_to_fit();
        scene.textures = nullptr;
        return;
    }
    for (size_t t = 0; t < scene.triangleCount(); ++t) {
        const Material& m = scene.materials[scene.triangleMaterial[t]];
        if (!m.readsUVs()) continue;
        if (t >= scene.triangleUV.size() || std::isnan(scene.triangleUV[t][0].x))
            throw InputError((m.isTextured() ? m.albedoTexture.file + ": texture"
                              : m.hasMetallicRoughnessMap()
                                  ? m.metallicRoughnessTexture.file + ": metallicRoughnessTexture"
                                  : m.emissionTexture.file + ": emission texture") +
                             " of material '" + m.name +
                             "' is on a mesh without texture coordinates (UVs)" +
                             (scene.sourcePath.empty() ? "" : " in " + scene.sourcePath));
    }
    scene.textures = std::make_shared<const SceneTextures>(scene, beforeDecoding);
}

namespace {

// OIIO's (s, t) of triangle @p tri at Embree's barycentric (u, v): t runs down the image.
glm::vec2 textureST(const Scene& scene, uint32_t tri, float u, float v) {
    VDB_BAKE_CHECK(scene.textures && tri < scene.triangleUV.size(),
                   "textured scene without openSceneTextures");
    const std::array<glm::vec2, 3>& uv = scene.triangleUV[tri];
    const float w = 1.f - u - v;
    const float s = w * uv[0].x + u * uv[1].x + v * uv[2].x;
    const float tv = w * uv[0].y + u * uv[1].y + v * uv[2].y;
    return {s, 1.f - tv};
}

}  // namespace

glm::vec3 texturedAlbedo(const Scene& scene, uint32_t tri, float u, float v) {
    const uint32_t mi = scene.triangleMaterial[tri];
    const glm::vec2 st = textureST(scene, tri, u, v);
    return scene.materials[mi].albedo * scene.textures->lookup(mi, st.x, st.y);
}

glm::vec2 texturedMetallicRoughness(const Scene& scene, uint32_t tri, float u, float v) {
    const uint32_t mi = scene.triangleMaterial[tri];
    const glm::vec2 st = textureST(scene, tri, u, v);
    const glm::vec3 texel = scene.textures->lookup(mi, TextureSlot::MetallicRoughness, st.x, st.y);
    const Material& m = scene.materials[mi];
    return {m.metallic * texel.z, m.roughness * texel.y};
}

glm::vec3 texturedEmission(const Scene& scene, uint32_t tri, float u, float v) {
    const uint32_t mi = scene.triangleMaterial[tri];
    const glm::vec2 st = textureST(scene, tri, u, v);
    return scene.materials[mi].emission *
           scene.textures->lookup(mi, TextureSlot::Emission, st.x, st.y);
}

glm::vec3 meanTriangleEmission(const Scene& scene, uint32_t tri) {
    const Material& m = scene.materials[scene.triangleMaterial[tri]];
    if (!m.hasEmissionMap()) return m.emission;
    VDB_BAKE_CHECK(scene.textures && tri < scene.triangleUV.size(),
                   "textured scene without openSceneTextures");
    // The triangle's size in texels picks the point count: about four points per texel it
    // covers, at least 16 and at most 4096 (k x k cells, each split into two triangles).
    const std::array<glm::vec2, 3>& uv = scene.triangleUV[tri];
    const glm::vec2 e1 = uv[1] - uv[0], e2 = uv[2] - uv[0];
    const glm::ivec2 size =
        scene.textures->size(scene.triangleMaterial[tri], TextureSlot::Emission);
    const double texels =
        0.5 * std::abs(double(e1.x) * e2.y - double(e1.y) * e2.x) * size.x * size.y;
    const int k = int(std::clamp(std::ceil(2.0 * std::sqrt(std::max(texels, 0.0))), 4.0, 64.0));
    // The centroids of the k^2 cells of the triangle's regular subdivision (k^2 equal triangles):
    // (i + 1/3, j + 1/3) / k for i + j < k, (i + 2/3, j + 2/3) / k for i + j < k - 1.
    glm::dvec3 sum(0.0);
    int n = 0;
    for (int i = 0; i < k; ++i)
        for (int j = 0; i + j < k; ++j)
            for (int up = 0; up < 2; ++up) {
                if (up && i + j >= k - 1) continue;
                const double third = up ? 2.0 / 3.0 : 1.0 / 3.0;
                const float a = float((i + third) / k), b = float((j + third) / k);
                sum += glm::dvec3(texturedEmission(scene, tri, a, b));
                ++n;
            }
    return glm::vec3(sum / double(n));
}

glm::vec3 meanAlbedo(const Scene& scene, uint32_t material) {
    const Material& m = scene.materials[material];
    if (!m.isTextured()) return m.albedo;
    VDB_BAKE_CHECK(scene.textures != nullptr, "textured scene without openSceneTextures");
    return m.albedo * scene.textures->mean(material);
}

}  // namespace vdb_bake
