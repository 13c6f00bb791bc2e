#include "vdb_bake/scene/texture.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imagecache.h>
#include <OpenImageIO/texture.h>
#include <tbb/enumerable_thread_specific.h>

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
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ref.contentHash = hashBytes(bytes.data(), bytes.size());
    return ref;
}

float srgbToLinear(float c) {
    if (c <= 0.04045f) return c / 12.92f;
    return std::pow((c + 0.055f) / 1.055f, 2.4f);
}

namespace {

OIIO::TextureOpt::Wrap oiioWrap(TextureRef::Wrap w) {
    switch (w) {
        case TextureRef::Wrap::Clamp: return OIIO::TextureOpt::WrapClamp;
        case TextureRef::Wrap::Mirror: return OIIO::TextureOpt::WrapMirror;
        default: return OIIO::TextureOpt::WrapPeriodic;
    }
}

// OIIO's message without its trailing newline, or a fallback.
std::string oiioError(const std::string& e) {
    std::string s = e;
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    const size_t nl = s.find('\n');
    if (nl != std::string::npos) s = s.substr(0, nl);
    return s.empty() ? "unknown OpenImageIO error" : s;
}

}  // namespace

struct SceneTextures::Impl {
    struct Entry {
        OIIO::TextureSystem::TextureHandle* handle = nullptr;
        bool srgb = true;
        bool grey = false;  // one or two channels (grey, grey + alpha): R = G = B = channel 0
        glm::vec3 mean{0.f};
        size_t bytes = 0;
        std::string file;
    };
    struct PerMaterial {
        int entry = -1;
        OIIO::TextureOpt opt;
    };
    OIIO::ImageCache* cache = nullptr;
    OIIO::TextureSystem* ts = nullptr;
    std::vector<std::unique_ptr<OIIO::Filesystem::IOMemReader>> proxies;  // embedded images
    std::vector<Entry> entries;
    std::vector<PerMaterial> materials;
    // Each thread's OIIO per-thread state, created here and destroyed with the cache: OIIO's
    // own thread-local state (get_perthread_info()) outlives a non-shared cache on the pool's
    // threads and released tiles of a destroyed cache at thread exit (an OIIO assertion).
    mutable tbb::enumerable_thread_specific<OIIO::TextureSystem::Perthread*> perThread{nullptr};

    OIIO::TextureSystem::Perthread* threadInfo() const {
        OIIO::TextureSystem::Perthread*& p = perThread.local();
        if (!p) p = ts->create_thread_info();
        return p;
    }

    ~Impl() {
        for (OIIO::TextureSystem::Perthread* p : perThread)
            if (p) ts->destroy_thread_info(p);
        if (ts) OIIO::TextureSystem::destroy(ts);
        if (cache) OIIO::ImageCache::destroy(cache);
    }
};

SceneTextures::SceneTextures(const Scene& scene) : mImpl(std::make_unique<Impl>()) {
    Impl& im = *mImpl;
    im.cache = OIIO::ImageCache::create(/*shared=*/false);
    im.cache->attribute("max_memory_MB", float(kTextureCacheMB));
    im.cache->attribute("autotile", 64);
    im.ts = OIIO::TextureSystem::create(/*shared=*/false, im.cache);
    std::map<std::string, int> byFile;
    im.materials.resize(scene.materials.size());
    for (size_t mi = 0; mi < scene.materials.size(); ++mi) {
        const Material& m = scene.materials[mi];
        if (!m.isTextured()) continue;
        const TextureRef& ref = m.albedoTexture;
        const std::string where = ref.file + ": texture of material '" + m.name + "': ";
        auto found = byFile.find(ref.file);
        if (found == byFile.end()) {
            const OIIO::ustring name(ref.file);
            if (ref.embedded) {
                im.proxies.push_back(std::make_unique<OIIO::Filesystem::IOMemReader>(
                    ref.embedded->data(), ref.embedded->size()));
                OIIO::ImageSpec config;
                void* proxy = im.proxies.back().get();
                config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
                if (!im.cache->add_file(name, nullptr, &config))
                    throw InputError(where + "cannot read the embedded image: " +
                                     oiioError(im.cache->geterror()));
            }
            Impl::Entry e;
            e.file = ref.file;
            e.handle = im.ts->get_texture_handle(name);
            OIIO::ImageSpec spec;
            if (!e.handle || !im.ts->get_imagespec(e.handle, nullptr, 0, spec))
                throw InputError(where + "cannot read the image: " + oiioError(im.ts->geterror()));
            if (spec.width <= 0 || spec.height <= 0 || spec.depth != 1 || spec.nchannels < 1)
                throw InputError(where + "not a 2D image");
            const auto base = OIIO::TypeDesc::BASETYPE(spec.format.basetype);
            e.srgb = !(base == OIIO::TypeDesc::FLOAT || base == OIIO::TypeDesc::HALF ||
                       base == OIIO::TypeDesc::DOUBLE);
            e.bytes = size_t(spec.width) * size_t(spec.height) * size_t(spec.nchannels) *
                      spec.format.size();
            // Read every pixel once, in bands of rows: the mean, and a check that the whole
            // file decodes (a truncated PNG has a good header).
            e.grey = spec.nchannels < 3;
            const int nc = e.grey ? 1 : 3;
            const int band = 64;
            std::vector<float> rows(size_t(spec.width) * size_t(band) * size_t(nc));
            glm::dvec3 sum(0.0);
            for (int y0 = spec.y; y0 < spec.y + spec.height; y0 += band) {
                const int y1 = std::min(y0 + band, spec.y + spec.height);
                if (!im.cache->get_pixels(name, 0, 0, spec.x, spec.x + spec.width, y0, y1, 0, 1, 0,
                                          nc, OIIO::TypeDesc::FLOAT, rows.data()))
                    throw InputError(where + "cannot read the pixels: " +
                                     oiioError(im.cache->geterror()));
                for (size_t i = 0; i < size_t(y1 - y0) * size_t(spec.width); ++i)
                    for (int k = 0; k < 3; ++k) {
                        const float raw = rows[i * size_t(nc) + size_t(std::min(k, nc - 1))];
                        sum[k] += e.srgb ? srgbToLinear(raw) : raw;
                    }
            }
            const glm::dvec3 mean = sum / (double(spec.width) * double(spec.height));
            e.mean = glm::vec3(mean);
            for (int k = 0; k < 3; ++k)
                if (!std::isfinite(e.mean[k]) || e.mean[k] < 0.f)
                    throw InputError(where + "has negative or non-finite texels");
            found = byFile.emplace(ref.file, int(im.entries.size())).first;
            im.entries.push_back(std::move(e));
        }
        Impl::PerMaterial& pm = im.materials[mi];
        pm.entry = found->second;
        pm.opt.swrap = oiioWrap(ref.wrapS);
        pm.opt.twrap = oiioWrap(ref.wrapT);
        pm.opt.interpmode = OIIO::TextureOpt::InterpClosest;
        pm.opt.mipmode = OIIO::TextureOpt::MipModeNoMIP;
        pm.opt.firstchannel = 0;
    }
}

SceneTextures::~SceneTextures() = default;

glm::vec3 SceneTextures::lookup(uint32_t material, float s, float t) const {
    const Impl::PerMaterial& pm = mImpl->materials[material];
    VDB_BAKE_CHECK(pm.entry >= 0, "texture lookup on an untextured material");
    const Impl::Entry& e = mImpl->entries[size_t(pm.entry)];
    OIIO::TextureOpt opt = pm.opt;  // texture() may write to it
    float rgb[3] = {0.f, 0.f, 0.f};
    if (!mImpl->ts->texture(e.handle, mImpl->threadInfo(), opt, s, t, 0.f, 0.f, 0.f,
                            0.f, e.grey ? 1 : 3, rgb))
        throw InputError(e.file + ": cannot read the texture: " + oiioError(mImpl->ts->geterror()));
    if (e.grey) rgb[1] = rgb[2] = rgb[0];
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
    for (const auto& e : mImpl->entries) n += e.bytes;
    return n;
}

void openSceneTextures(Scene& scene) {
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
    scene.textures = std::make_shared<const SceneTextures>(scene);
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
