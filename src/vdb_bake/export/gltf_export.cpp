#include "vdb_bake/export/gltf_export.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <unordered_map>

#include <glm/gtc/quaternion.hpp>
#include <nlohmann/json.hpp>

#include "vdb_bake/util/error.h"
#include "vdb_bake/util/image_codec.h"
#include "vdb_bake/version.h"

namespace vdb_bake {

namespace {

using json = nlohmann::json;

// glTF's enums (glTF 2.0 specification, 5.1 accessors, 5.26 samplers).
constexpr int kFloat = 5126, kUnsignedInt = 5125;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;
// vdb_bake looks up the closest texel (scene/texture.h): so does the file, magnified; minified,
// mipmaps stand in for the renderer's samples per pixel.
constexpr int kNearest = 9728, kNearestMipmapLinear = 9986;
// A lightmap is filtered as engines filter lightmaps, and clamped: its charts do not tile.
constexpr int kLinear = 9729, kLinearMipmapLinear = 9987, kClampToEdge = 33071;

int wrapMode(TextureRef::Wrap w) {
    switch (w) {
        case TextureRef::Wrap::Clamp:
            return 33071;
        case TextureRef::Wrap::Mirror:
            return 33648;
        case TextureRef::Wrap::Repeat:
            break;
    }
    return 10497;
}

// One vertex of a primitive: corners equal in all of these share it.
struct Vertex {
    glm::vec3 position, normal, color;
    glm::vec2 uv;
    bool operator==(const Vertex& o) const { return std::memcmp(this, &o, sizeof *this) == 0; }
};
struct VertexHash {
    size_t operator()(const Vertex& v) const {
        uint64_t h = 1469598103934665603ull;
        const auto* b = reinterpret_cast<const unsigned char*>(&v);
        for (size_t i = 0; i < sizeof v; ++i) h = (h ^ b[i]) * 1099511628211ull;
        return size_t(h);
    }
};

class Binary {
public:
    /// Appends @p bytes as a new buffer view (4-byte aligned); returns its index.
    int view(const void* bytes, size_t size, json& views, int target = 0) {
        while (mData.size() % 4) mData.push_back('\0');
        json v = {{"buffer", 0}, {"byteOffset", mData.size()}, {"byteLength", size}};
        if (target) v["target"] = target;
        views.push_back(v);
        mData.append(static_cast<const char*>(bytes), size);
        return int(views.size()) - 1;
    }
    /// A float accessor of @p count elements of @p type ("VEC3", "VEC2") over @p data in a new
    /// vertex buffer view, with min and max when @p lo is given (POSITION's); returns its index.
    int floats(const std::vector<float>& data, const char* type, size_t count, json& views,
               json& accessors, const glm::vec3* lo = nullptr, const glm::vec3* hi = nullptr) {
        const int v = view(data.data(), data.size() * sizeof(float), views, kArrayBuffer);
        json a = {{"bufferView", v}, {"componentType", kFloat}, {"count", count}, {"type", type}};
        if (lo) {
            a["min"] = {lo->x, lo->y, lo->z};
            a["max"] = {hi->x, hi->y, hi->z};
        }
        accessors.push_back(a);
        return int(accessors.size()) - 1;
    }
    /// The triangles' index accessor over @p indices in a new index buffer view.
    int indices(const std::vector<uint32_t>& indices, json& views, json& accessors) {
        const int v =
            view(indices.data(), indices.size() * sizeof(uint32_t), views, kElementArrayBuffer);
        accessors.push_back({{"bufferView", v},
                             {"componentType", kUnsignedInt},
                             {"count", indices.size()},
                             {"type", "SCALAR"}});
        return int(accessors.size()) - 1;
    }
    const std::string& data() const { return mData; }

private:
    std::string mData;
};

// Linear [0, 1] to sRGB-encoded (IEC 61966-2-1), rounded to 8 bits.
unsigned char srgb8(float c) {
    const float s = c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.f / 2.4f) - 0.055f;
    return static_cast<unsigned char>(std::lround(std::clamp(s, 0.f, 1.f) * 255.f));
}

std::string readImage(const TextureRef& t, std::string& mime) {
    std::string ext = t.embedded ? t.formatHint : t.file.substr(t.file.find_last_of('.') + 1);
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == "png")
        mime = "image/png";
    else if (ext == "jpg" || ext == "jpeg")
        mime = "image/jpeg";
    else
        return {};
    if (t.embedded) return *t.embedded;
    std::ifstream in(t.file, std::ios::binary);
    if (!in) throw InputError(t.file + ": cannot read the texture for the glTF export");
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

}  // namespace

void writeGlb(const Scene& scene, const LitMesh& mesh, const std::vector<Lightmap>& lightmaps,
              const std::string& path, GltfExportStats* stats, const Interrupter* interrupter,
              OutputGroup* group) {
    GltfExportStats st;
    const bool haveUV = !scene.triangleUV.empty();
    json views = json::array(), accessors = json::array(), primitives = json::array(),
         materials = json::array(), textures = json::array(), images = json::array(),
         samplers = json::array();
    Binary bin;

    // Triangles by the material of their source triangle, in material order.
    std::map<uint32_t, std::vector<size_t>> byMaterial;
    for (size_t t = 0; t < mesh.triangles.size(); ++t)
        byMaterial[scene.triangleMaterial[mesh.parent[t]]].push_back(t);

    // COLOR_0 holds normalized colours (glTF 2.0, 3.7.2.1: float COLOR_n in [0, 1]; the
    // validator's ACCESSOR_NON_CLAMPED): the light is scaled so the brightest channel of a
    // corner that does not emit is 1 (an emitter's own corners, clipped if brighter, hold only
    // the light it reflects: its emission goes to emissiveFactor at the same scale). The scale is
    // in the asset's extras, to recover W/(sr m^2).
    float brightest = 0.f;
    for (size_t t = 0; t < mesh.triangles.size(); ++t)
        if (!scene.materials[scene.triangleMaterial[mesh.parent[t]]].isEmissive())
            for (int k = 0; k < 3; ++k) {
                const glm::vec3& c = mesh.light[3 * t + k];
                brightest = std::max(brightest, std::max(c.r, std::max(c.g, c.b)));
            }
    for (const Lightmap& map : lightmaps) brightest = std::max(brightest, map.brightestLight);
    const float lightScale = brightest > 0.f ? 1.f / brightest : 1.f;
    st.lightScale = lightScale;

    std::map<size_t, int> textureOf;               // scene material -> glTF texture
    bool unlit = false, emissiveStrength = false;  // extensions used
    for (const auto& [materialIndex, tris] : byMaterial) {
        checkInterrupt(interrupter);
        const Material& m = scene.materials[materialIndex];
        const bool emissive = m.isEmissive();
        std::vector<Vertex> vertices;
        std::vector<uint32_t> indices;
        std::unordered_map<Vertex, uint32_t, VertexHash> seen;
        glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
        for (size_t t : tris) {
            const uint32_t parent = mesh.parent[t];
            glm::dvec3 n = scene.geometricNormal(parent);
            const double len = glm::length(n);
            n = len > 0.0 ? n / len : glm::dvec3(0.0, 1.0, 0.0);
            if (mesh.backSide[t]) n = -n;
            for (int k = 0; k < 3; ++k) {
                Vertex v{};
                v.position = mesh.positions[mesh.triangles[t][k]];
                v.normal = glm::vec3(n);
                const glm::vec3& light = mesh.light[3 * t + k];
                v.color = glm::clamp(lightScale * light, 0.f, 1.f);
                st.clipped += v.color != lightScale * light;
                if (haveUV) {
                    const glm::vec3& b = mesh.barycentric[3 * t + k];
                    const auto& uv = scene.triangleUV[parent];
                    // glTF's v runs down the image; vdb_bake's (OBJ's) up.
                    const glm::vec2 p = b.x * uv[0] + b.y * uv[1] + b.z * uv[2];
                    // A triangle of a mesh without UVs has NaN ones (Scene::triangleUV): 0.
                    v.uv = std::isfinite(p.x) && std::isfinite(p.y) ? glm::vec2(p.x, 1.f - p.y)
                                                                    : glm::vec2(0.f);
                }
                auto [it, added] = seen.emplace(v, uint32_t(vertices.size()));
                if (added) {
                    vertices.push_back(v);
                    lo = glm::min(lo, v.position);
                    hi = glm::max(hi, v.position);
                }
                indices.push_back(it->second);
            }
        }
        const size_t count = vertices.size();
        std::vector<float> pos(3 * count), nor(3 * count), col(3 * count), uv(2 * count);
        for (size_t i = 0; i < count; ++i) {
            for (int c = 0; c < 3; ++c) {
                pos[3 * i + c] = vertices[i].position[c];
                nor[3 * i + c] = vertices[i].normal[c];
                col[3 * i + c] = vertices[i].color[c];
            }
            uv[2 * i] = vertices[i].uv.x;
            uv[2 * i + 1] = vertices[i].uv.y;
        }
        auto accessor = [&](const std::vector<float>& data, const char* type, bool bounds) {
            return bin.floats(data, type, count, views, accessors, bounds ? &lo : nullptr, &hi);
        };
        json attributes = {{"POSITION", accessor(pos, "VEC3", true)},
                           {"NORMAL", accessor(nor, "VEC3", false)},
                           {"COLOR_0", accessor(col, "VEC3", false)}};
        const bool textured = haveUV && m.isTextured();
        if (textured) attributes["TEXCOORD_0"] = accessor(uv, "VEC2", false);
        const int indexAccessor = bin.indices(indices, views, accessors);

        // Its material.
        const glm::vec3 base = m.albedo;
        json pbr = {{"baseColorFactor", {base.x, base.y, base.z, 1.0}},
                    {"metallicFactor", 0.0},
                    {"roughnessFactor", 1.0}};
        if (textured) {
            auto it = textureOf.find(materialIndex);
            if (it == textureOf.end()) {
                std::string mime;
                const std::string bytes = readImage(m.albedoTexture, mime);
                int texture = -1;
                if (bytes.empty()) {
                    st.warnings.push_back("material " + m.name + ": texture " +
                                          m.albedoTexture.file +
                                          " is neither PNG nor JPEG (glTF's image formats); "
                                          "exported without it");
                } else {
                    const int view = bin.view(bytes.data(), bytes.size(), views);
                    images.push_back({{"bufferView", view}, {"mimeType", mime}});
                    samplers.push_back({{"magFilter", kNearest},
                                        {"minFilter", kNearestMipmapLinear},
                                        {"wrapS", wrapMode(m.albedoTexture.wrapS)},
                                        {"wrapT", wrapMode(m.albedoTexture.wrapT)}});
                    textures.push_back({{"source", int(images.size()) - 1},
                                        {"sampler", int(samplers.size()) - 1}});
                    texture = int(textures.size()) - 1;
                    ++st.textures;
                }
                it = textureOf.emplace(materialIndex, texture).first;
            }
            if (it->second >= 0) pbr["baseColorTexture"] = {{"index", it->second}};
        }
        json material = {{"name", m.name}, {"pbrMetallicRoughness", pbr}, {"doubleSided", true}};
        if (emissive) {
            // Its emission at COLOR_0's scale: emissiveFactor in [0, 1] times a strength
            // (KHR_materials_emissive_strength) when brighter than 1. Not unlit, whose
            // emission engines ignore: base colour x COLOR_0 under the engine's lights.
            if (m.hasEmissionMap())
                st.warnings.push_back("material " + m.name + ": emission texture " +
                                      m.emissionTexture.file + " not exported (its factor is)");
            const glm::vec3 e = m.emission * lightScale;
            const float peak = std::max(e.r, std::max(e.g, e.b));
            const glm::vec3 factor = peak > 1.f ? e / peak : e;
            material["emissiveFactor"] = {factor.r, factor.g, factor.b};
            if (peak > 1.f) {
                material["extensions"] = {
                    {"KHR_materials_emissive_strength", {{"emissiveStrength", peak}}}};
                emissiveStrength = true;
            }
        } else {
            material["extensions"] = {{"KHR_materials_unlit", json::object()}};
            unlit = true;
        }
        materials.push_back(material);
        primitives.push_back({{"attributes", attributes},
                              {"indices", indexAccessor},
                              {"material", int(materials.size()) - 1},
                              {"mode", 4}});
        ++st.primitives;
        st.vertices += count;
        st.triangles += tris.size();
    }

    const double scale = scene.metersPerUnit;
    json meshes = json::array(), nodes = json::array(), sceneNodes = json::array();
    auto addNode = [&](const std::string& name, int meshIndex) {
        json node = {{"name", name}, {"mesh", meshIndex}};
        if (scale != 1.0) node["scale"] = {scale, scale, scale};
        nodes.push_back(node);
        sceneNodes.push_back(int(nodes.size()) - 1);
    };
    if (!primitives.empty()) {
        meshes.push_back({{"name", "vdb_bake_lit"}, {"primitives", primitives}});
        addNode("vdb_bake", 0);
    }

    // The lightmapped objects: a mesh, an image and an unlit material each.
    for (const Lightmap& map : lightmaps) {
        checkInterrupt(interrupter);
        struct LmVertex {
            glm::vec3 position, normal;
            glm::vec2 uv;
            bool operator==(const LmVertex& o) const {
                return std::memcmp(this, &o, sizeof *this) == 0;
            }
        };
        struct LmHash {
            size_t operator()(const LmVertex& v) const {
                uint64_t h = 1469598103934665603ull;
                const auto* b = reinterpret_cast<const unsigned char*>(&v);
                for (size_t i = 0; i < sizeof v; ++i) h = (h ^ b[i]) * 1099511628211ull;
                return size_t(h);
            }
        };
        std::vector<LmVertex> vertices;
        std::vector<uint32_t> indices;
        std::unordered_map<LmVertex, uint32_t, LmHash> seen;
        glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
        const std::vector<uint32_t>& tris = map.triangles;
        for (size_t i = 0; i < tris.size(); ++i) {
            const uint32_t t = tris[i];
            glm::dvec3 n = glm::normalize(scene.geometricNormal(t));
            if (map.backSide[i]) n = -n;
            const auto& lm = scene.triangleLightmapUV[t];
            for (int k = 0; k < 3; ++k) {
                LmVertex v{};
                v.position = scene.vertex(t, k);
                v.normal = glm::vec3(n);
                // glTF's v runs down the image; vdb_bake's up.
                v.uv = glm::vec2(lm[size_t(k)].x, 1.f - lm[size_t(k)].y);
                auto [it, added] = seen.emplace(v, uint32_t(vertices.size()));
                if (added) {
                    vertices.push_back(v);
                    lo = glm::min(lo, v.position);
                    hi = glm::max(hi, v.position);
                }
                indices.push_back(it->second);
            }
        }
        const size_t count = vertices.size();
        std::vector<float> pos(3 * count), nor(3 * count), uv(2 * count);
        for (size_t i = 0; i < count; ++i) {
            for (int c = 0; c < 3; ++c) {
                pos[3 * i + c] = vertices[i].position[c];
                nor[3 * i + c] = vertices[i].normal[c];
            }
            for (int c = 0; c < 2; ++c) uv[2 * i + c] = vertices[i].uv[c];
        }
        auto accessor = [&](const std::vector<float>& data, const char* type, bool bounds) {
            return bin.floats(data, type, count, views, accessors, bounds ? &lo : nullptr, &hi);
        };
        json attributes = {{"POSITION", accessor(pos, "VEC3", true)},
                           {"NORMAL", accessor(nor, "VEC3", false)},
                           {"TEXCOORD_0", accessor(uv, "VEC2", false)}};
        const int indexAccessor = bin.indices(indices, views, accessors);

        // The image: the baked shading at COLOR_0's scale, 8-bit sRGB.
        std::vector<unsigned char> pixels(size_t(map.size) * size_t(map.size) * 3);
        for (size_t i = 0; i < map.shading.size(); ++i) {
            const glm::vec3 c = map.shading[i] * lightScale;
            st.clippedTexels += map.coverage[i] == 1 && (c.r > 1.f || c.g > 1.f || c.b > 1.f);
            for (int k = 0; k < 3; ++k) pixels[3 * i + size_t(k)] = srgb8(c[k]);
        }
        ImageEncoding encoding;
        encoding.width = encoding.height = map.size;
        encoding.channels = 3;
        encoding.fileType = PixelType::UInt8;
        std::vector<unsigned char> png;
        std::string error;
        if (!imageCodec().encode("lightmap.png", encoding, PixelType::UInt8, pixels.data(), png,
                                 error))
            throw InputError(path + ": cannot encode the lightmap of '" + map.name +
                             "' as PNG: " + error);
        const int imageView = bin.view(png.data(), png.size(), views);
        images.push_back({{"name", map.name + " lightmap"},
                          {"bufferView", imageView},
                          {"mimeType", "image/png"}});
        samplers.push_back({{"magFilter", kLinear},
                            {"minFilter", kLinearMipmapLinear},
                            {"wrapS", kClampToEdge},
                            {"wrapT", kClampToEdge}});
        textures.push_back(
            {{"source", int(images.size()) - 1}, {"sampler", int(samplers.size()) - 1}});
        ++st.textures;
        json pbr = {{"baseColorFactor", {1.0, 1.0, 1.0, 1.0}},
                    {"baseColorTexture", {{"index", int(textures.size()) - 1}}},
                    {"metallicFactor", 0.0},
                    {"roughnessFactor", 1.0}};
        materials.push_back({{"name", map.name + " (vdb_bake lightmap)"},
                             {"pbrMetallicRoughness", pbr},
                             {"doubleSided", true},
                             {"extensions", {{"KHR_materials_unlit", json::object()}}}});
        unlit = true;
        meshes.push_back({{"name", map.name},
                          {"primitives",
                           {{{"attributes", attributes},
                             {"indices", indexAccessor},
                             {"material", int(materials.size()) - 1},
                             {"mode", 4}}}}});
        addNode(map.name, int(meshes.size()) - 1);
        ++st.primitives;
        ++st.lightmaps;
        st.vertices += count;
        st.lightmapTriangles += tris.size();
    }
    json cameras = json::array();
    // The scene's cameras, in metres as the mesh's node: a glTF camera looks down its -z with
    // +y up. glTF has only a vertical field of view: a camera whose angle spans the shorter
    // image axis (JSON scenes) gets it as yfov when its aspect is unknown or landscape (exact
    // for the landscape images most renders are), converted for a portrait aspect.
    for (const Camera& c : scene.cameras) {
        const glm::dvec3 eye(c.eye), f = glm::normalize(glm::dvec3(c.target) - eye);
        const glm::dvec3 right = glm::normalize(glm::cross(f, glm::dvec3(c.up)));
        const glm::dvec3 up = glm::cross(right, f);
        const glm::dquat q = glm::quat_cast(glm::dmat3(right, up, -f));
        double yfov = glm::radians(double(c.fovDegrees));
        if (c.fovAxis == FovAxis::Shorter && c.aspectRatio > 0.f && c.aspectRatio < 1.f)
            yfov = 2.0 * std::atan(std::tan(0.5 * yfov) / double(c.aspectRatio));
        json perspective = {{"yfov", yfov}, {"znear", 1e-3}};
        if (c.aspectRatio > 0.f) perspective["aspectRatio"] = c.aspectRatio;
        cameras.push_back({{"name", c.name.empty() ? std::string("camera") : c.name},
                           {"type", "perspective"},
                           {"perspective", perspective}});
        nodes.push_back({{"name", c.name.empty() ? std::string("camera") : c.name},
                         {"camera", int(cameras.size()) - 1},
                         {"translation", {eye.x * scale, eye.y * scale, eye.z * scale}},
                         {"rotation", {q.x, q.y, q.z, q.w}}});
        sceneNodes.push_back(int(nodes.size()) - 1);
    }
    json extras = {{"vdb_bake_light",
                    "COLOR_0 = baked diffuse light E/pi x vdb_bake_light_scale, linear (E/pi in "
                    "W/(sr m^2)); shown as base colour x COLOR_0 (KHR_materials_unlit)"},
                   {"vdb_bake_light_scale", lightScale}};
    if (!lightmaps.empty())
        extras["vdb_bake_lightmap"] =
            "a lightmapped object's baseColorTexture (sRGB, on TEXCOORD_0: the source's lightmap "
            "UVs) = albedo x E/pi x vdb_bake_light_scale; shown as it is (KHR_materials_unlit)";
    json doc = {{"asset",
                 {{"version", "2.0"},
                  {"generator", std::string("vdb_bake ") + kVersion},
                  {"extras", extras}}},
                {"scene", 0},
                {"scenes", {{{"nodes", sceneNodes}}}},
                {"nodes", nodes},
                {"meshes", meshes},
                {"materials", materials},
                {"accessors", accessors},
                {"bufferViews", views},
                {"buffers", {{{"byteLength", bin.data().size()}}}}};
    if (!cameras.empty()) doc["cameras"] = cameras;
    json used = json::array();
    if (unlit) used.push_back("KHR_materials_unlit");
    if (emissiveStrength) used.push_back("KHR_materials_emissive_strength");
    if (!used.empty()) doc["extensionsUsed"] = used;
    if (!images.empty()) {
        doc["images"] = images;
        doc["samplers"] = samplers;
        doc["textures"] = textures;
    }
    if (meshes.empty()) throw InputError(path + ": the scene has no triangles to export");

    std::string text = doc.dump();
    while (text.size() % 4) text.push_back(' ');
    std::string data = bin.data();
    while (data.size() % 4) data.push_back('\0');
    auto u32 = [](std::string& s, uint32_t v) { s.append(reinterpret_cast<const char*>(&v), 4); };
    std::string glb;
    glb.reserve(12 + 8 + text.size() + 8 + data.size());
    glb.append("glTF", 4);
    u32(glb, 2);
    u32(glb, uint32_t(12 + 8 + text.size() + 8 + data.size()));
    u32(glb, uint32_t(text.size()));
    glb.append("JSON", 4);
    glb += text;
    u32(glb, uint32_t(data.size()));
    glb.append("BIN\0", 4);
    glb += data;
    if (glb.size() > 0xffffffffull)
        throw InputError(path + ": the glTF would exceed 4 GiB (a .glb's limit); lower " VDB_OPT(
                                    "max_triangles"));
    writeFileAtomic(path, glb, interrupter, group);
    st.bytes = glb.size();
    if (stats) *stats = st;
}

}  // namespace vdb_bake
