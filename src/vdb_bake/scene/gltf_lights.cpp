#include "vdb_bake/scene/gltf_lights.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/trigonometric.hpp>
#include <nlohmann/json.hpp>

#include "vdb_bake/scene/camera_rules.h"
#include "vdb_bake/util/constants.h"
#include "vdb_bake/util/error.h"

using nlohmann::json;

namespace vdb_bake {

std::string gltfJsonText(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (bytes.size() >= 20 && bytes.compare(0, 4, "glTF") == 0) {
        uint32_t chunkLength = 0, chunkType = 0;
        std::memcpy(&chunkLength, bytes.data() + 12, 4);
        std::memcpy(&chunkType, bytes.data() + 16, 4);
        if (chunkType != 0x4E4F534Au || 20ull + chunkLength > bytes.size())
            throw InputError(path + ": malformed glb (first chunk is not JSON)");
        return bytes.substr(20, chunkLength);
    }
    return bytes;
}

namespace {

struct Reader {
    std::string path;

    [[noreturn]] void fail(const std::string& what) const { throw InputError(path + ": " + what); }

    double number(const json& j, const std::string& where) const {
        if (!j.is_number()) fail(where + " is not a number");
        const double v = j.get<double>();
        if (!std::isfinite(v)) fail(where + " is not finite");
        return v;
    }
    /// @p n numbers of array @p key of @p obj, or @p fallback when the key is absent.
    std::vector<double> numbers(const json& obj, const char* key, size_t n,
                                std::vector<double> fallback, const std::string& where) const {
        if (!obj.contains(key)) return fallback;
        const json& a = obj[key];
        if (!a.is_array() || a.size() != n)
            fail(where + "." + key + " is not an array of " + std::to_string(n) + " numbers");
        std::vector<double> v(n);
        for (size_t i = 0; i < n; ++i) v[i] = number(a[i], where + "." + key);
        return v;
    }
    double numberOr(const json& obj, const char* key, double fallback,
                    const std::string& where) const {
        return obj.contains(key) ? number(obj[key], where + "." + key) : fallback;
    }
    std::string stringOr(const json& obj, const char* key, const std::string& fallback) const {
        if (obj.contains(key) && obj[key].is_string()) {
            std::string s = obj[key].get<std::string>();
            if (s.find('\0') == std::string::npos && !s.empty()) return s;
        }
        return fallback;
    }
    /// Index @p key of @p obj into an array of @p size entries; -1 when absent.
    long index(const json& obj, const char* key, size_t size, const std::string& where) const {
        if (!obj.contains(key)) return -1;
        const json& v = obj[key];
        if (!v.is_number_integer() || v.get<long long>() < 0 || size_t(v.get<long long>()) >= size)
            fail(where + "." + key + " is not an index below " + std::to_string(size));
        return long(v.get<long long>());
    }
};

// A node's local transform: `matrix` (column-major) or translation * rotation * scale.
glm::dmat4 localTransform(const Reader& r, const json& node, const std::string& where) {
    if (node.contains("matrix")) {
        const std::vector<double> m = r.numbers(node, "matrix", 16, {}, where);
        glm::dmat4 M;
        for (int c = 0; c < 4; ++c)
            for (int k = 0; k < 4; ++k) M[c][k] = m[size_t(c * 4 + k)];
        return M;
    }
    const std::vector<double> t = r.numbers(node, "translation", 3, {0, 0, 0}, where);
    const std::vector<double> q = r.numbers(node, "rotation", 4, {0, 0, 0, 1}, where);  // x y z w
    const std::vector<double> s = r.numbers(node, "scale", 3, {1, 1, 1}, where);
    glm::dquat rot(q[3], q[0], q[1], q[2]);  // glm: (w, x, y, z)
    const double len = glm::length(rot);
    if (!(len > 0.0)) r.fail(where + ".rotation is a zero quaternion");
    rot /= len;
    glm::dmat4 M = glm::mat4_cast(rot);
    for (int c = 0; c < 3; ++c) M[c] *= s[size_t(c)];
    M[3] = glm::dvec4(t[0], t[1], t[2], 1.0);
    return M;
}

// True when Blender's glTF exporter wrote the file (asset.generator "Khronos glTF Blender I/O
// vX.Y.Z"): its spots are Blender's, innerConeAngle = (1 - blend) x outerConeAngle.
bool writtenByBlender(const json& root) {
    if (!root.contains("asset") || !root["asset"].is_object()) return false;
    const json& a = root["asset"];
    if (!a.contains("generator") || !a["generator"].is_string()) return false;
    return a["generator"].get<std::string>().rfind("Khronos glTF Blender I/O", 0) == 0;
}

struct Walker {
    const Reader& r;
    const json& root;
    const glm::dmat4& transform;
    Scene& scene;
    std::vector<bool> onPath;  // cycle check

    const json& lightsArray() const {
        static const json empty = json::array();
        if (!root.contains("extensions") || !root["extensions"].is_object()) return empty;
        const json& ext = root["extensions"];
        if (!ext.contains("KHR_lights_punctual")) return empty;
        const json& k = ext["KHR_lights_punctual"];
        if (!k.is_object() || !k.contains("lights") || !k["lights"].is_array()) return empty;
        return k["lights"];
    }

    void visit(size_t n, const glm::dmat4& parent, int depth) {
        const json& nodes = root["nodes"];
        const std::string where = "nodes[" + std::to_string(n) + "]";
        if (onPath[n]) r.fail(where + ": the node hierarchy has a cycle");
        if (depth > 1000) r.fail(where + ": the node hierarchy is deeper than 1000 levels");
        const json& node = nodes[n];
        if (!node.is_object()) r.fail(where + " is not an object");
        const glm::dmat4 world = parent * localTransform(r, node, where);
        const std::string nodeName = r.stringOr(node, "name", "");
        if (node.contains("extensions") && node["extensions"].is_object() &&
            node["extensions"].contains("KHR_lights_punctual")) {
            const json& ext = node["extensions"]["KHR_lights_punctual"];
            if (!ext.is_object())
                r.fail(where + ".extensions.KHR_lights_punctual is not an object");
            const json& lights = lightsArray();
            const long li =
                r.index(ext, "light", lights.size(), where + ".extensions.KHR_lights_punctual");
            if (li >= 0) addLight(size_t(li), lights[size_t(li)], nodeName, transform * world);
        }
        if (node.contains("camera")) {
            const json& cams = root.contains("cameras") && root["cameras"].is_array()
                                   ? root["cameras"]
                                   : json::array();
            const long ci = r.index(node, "camera", cams.size(), where);
            addCamera(size_t(ci), cams[size_t(ci)], nodeName, transform * world);
        }
        if (node.contains("children")) {
            const json& ch = node["children"];
            if (!ch.is_array()) r.fail(where + ".children is not an array");
            onPath[n] = true;
            for (const json& c : ch) {
                if (!c.is_number_integer() || c.get<long long>() < 0 ||
                    size_t(c.get<long long>()) >= nodes.size())
                    r.fail(where + ".children holds an invalid node index");
                visit(size_t(c.get<long long>()), world, depth + 1);
            }
            onPath[n] = false;
        }
    }

    void addLight(size_t li, const json& light, const std::string& nodeName, const glm::dmat4& M) {
        const std::string lw = "KHR_lights_punctual light " + std::to_string(li);
        if (!light.is_object()) r.fail(lw + " is not an object");
        const std::string name = r.stringOr(light, "name", nodeName.empty() ? lw : nodeName);
        const std::string what = "light '" + name + "'";
        if (!light.contains("type") || !light["type"].is_string()) r.fail(what + " has no type");
        const std::string type = light["type"].get<std::string>();
        const std::vector<double> colour = r.numbers(light, "color", 3, {1, 1, 1}, what);
        const double intensity = r.numberOr(light, "intensity", 1.0, what);
        for (double c : colour)
            if (c < 0) r.fail(what + ": color must be >= 0");
        if (intensity < 0) r.fail(what + ": intensity must be >= 0");
        const glm::dvec3 photometric = glm::dvec3(colour[0], colour[1], colour[2]) * intensity;
        const glm::dvec3 position = glm::dvec3(M * glm::dvec4(0, 0, 0, 1));
        const glm::dvec3 axis = glm::dvec3(M * glm::dvec4(0, 0, -1, 0));
        auto unitAxis = [&] {
            const double len = glm::length(axis);
            if (!(len > 0.0) || !std::isfinite(len))
                r.fail(what + ": its node transform has no direction (-Z maps to zero)");
            return glm::vec3(axis / len);
        };
        if (light.contains("range"))
            scene.importNotes.push_back(
                path() + ": " + what +
                ": range ignored (vdb_bake's lights fall off as 1/d^2 at any distance)");
        if (type == "point") {
            PointLight l;
            l.name = name;
            l.position = glm::vec3(position);
            l.power = glm::vec3(photometric * (4.0 * kPi / kLumensPerWatt));  // cd -> W/sr -> W
            scene.pointLights.push_back(l);
        } else if (type == "spot") {
            SpotLight l;
            l.name = name;
            l.position = glm::vec3(position);
            l.direction = unitAxis();
            l.intensity = glm::vec3(photometric / kLumensPerWatt);  // cd -> W/sr
            double inner = 0.0, outer = 0.25 * kPi;                 // the extension's defaults
            if (light.contains("spot")) {
                const json& s = light["spot"];
                if (!s.is_object()) r.fail(what + ": spot is not an object");
                inner = r.numberOr(s, "innerConeAngle", inner, what + ".spot");
                outer = r.numberOr(s, "outerConeAngle", outer, what + ".spot");
            }
            // glTF asks inner < outer; Blender's exporter writes inner == outer for a spot of
            // blend 0 (a hard edge), so equality is accepted.
            if (!(inner >= 0.0 && inner <= outer && outer > 0.0 && outer <= 0.5 * kPi + 1e-6))
                r.fail(what + ": cone angles innerConeAngle " + std::to_string(inner) +
                       ", outerConeAngle " + std::to_string(outer) +
                       " are not 0 <= inner <= outer <= pi/2");
            l.innerAngle = float(inner);
            l.outerAngle = std::min(float(outer), float(0.5 * kPi));
            if (l.innerAngle > l.outerAngle) l.innerAngle = l.outerAngle;
            if (writtenByBlender(root)) {
                // Blender's curve back: blend = 1 - inner / outer (what Blender's importer does).
                l.curve = SpotCurve::Blender;
                l.blend = float(std::clamp(1.0 - inner / outer, 0.0, 1.0));
            }
            scene.spotLights.push_back(l);
        } else if (type == "directional") {
            DirectionalLight l;
            l.name = name;
            l.direction = unitAxis();
            l.irradiance = glm::vec3(photometric / kLumensPerWatt);  // lux -> W/m^2
            scene.directionalLights.push_back(l);
        } else {
            r.fail(what + " has type '" + type +
                   "', which vdb_bake does not support (KHR_lights_punctual: point, spot, "
                   "directional)");
        }
    }

    void addCamera(size_t ci, const json& cam, const std::string& nodeName, const glm::dmat4& M) {
        const std::string cw = "camera " + std::to_string(ci);
        if (!cam.is_object()) r.fail(cw + " is not an object");
        std::string name = nodeName.empty() ? r.stringOr(cam, "name", cw) : nodeName;
        const std::string what = "camera '" + name + "'";
        const std::string type =
            cam.contains("type") && cam["type"].is_string() ? cam["type"].get<std::string>() : "";
        if (type != "perspective" || !cam.contains("perspective")) {
            scene.importNotes.push_back(path() + ": " + what + " (type '" + type +
                                        "') skipped: vdb_bake renders perspective cameras only");
            return;
        }
        const json& p = cam["perspective"];
        if (!p.is_object()) r.fail(what + ": perspective is not an object");
        if (!p.contains("yfov")) r.fail(what + ": perspective has no yfov");
        const double yfov = r.number(p["yfov"], what + ".perspective.yfov");
        // The angle is kept in float degrees: a yfov just below pi rounds to 180 there, and one
        // of 1e-300 to 0, which a camera cannot have (the render's field of view is in (0, 180)).
        const float degrees = float(glm::degrees(yfov));
        if (!(yfov > 0.0 && yfov < kPi) || !fovProblem(degrees).empty()) {
            char buf[64];
            std::snprintf(buf, sizeof buf, "%.17g rad (%.9g degrees)", yfov, double(degrees));
            r.fail(what + ": yfov " + buf + " is not in (0, pi) rad, (0, 180) degrees");
        }
        const double aspect = r.numberOr(p, "aspectRatio", 0.0, what + ".perspective");
        if (aspect < 0.0) r.fail(what + ": aspectRatio must be > 0");
        // Several nodes may show one camera; names stay unique for --camera.
        for (int k = 2; scene.findCamera(name); ++k)
            name = (nodeName.empty() ? r.stringOr(cam, "name", cw) : nodeName) + "." +
                   std::to_string(k);
        Camera c;
        c.name = name;
        const glm::dvec3 eye = glm::dvec3(M * glm::dvec4(0, 0, 0, 1));
        const glm::dvec3 look = glm::dvec3(M * glm::dvec4(0, 0, -1, 0));
        const glm::dvec3 up = glm::dvec3(M * glm::dvec4(0, 1, 0, 0));
        const double ll = glm::length(look), lu = glm::length(up);
        if (!(ll > 0.0) || !(lu > 0.0) || !std::isfinite(ll) || !std::isfinite(lu))
            r.fail(what + ": its node transform is degenerate");
        c.eye = glm::vec3(eye);
        c.target = glm::vec3(eye + look / ll);
        c.up = glm::vec3(up / lu);
        c.fovDegrees = degrees;
        c.fovAxis = FovAxis::Vertical;
        c.aspectRatio = float(aspect);
        scene.cameras.push_back(c);
    }

    const std::string& path() const { return r.path; }
};

// %XX escapes decoded (a URI's reserved characters, RFC 3986); the text as it is when one is
// malformed.
std::string percentDecoded(const std::string& s) {
    std::string out;
    for (size_t i = 0; i < s.size(); ++i) {
        if (s[i] == '%' && i + 2 < s.size() &&
            std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
            std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
            out += char(std::stoi(s.substr(i + 1, 2), nullptr, 16));
            i += 2;
        } else {
            out += s[i];
        }
    }
    return out;
}

// The external buffers (`buffers[].uri` that is not a data URI) as files of the scene
// (Scene::inputFiles): Assimp reads them, so no output may replace one. The URI as written and
// percent-decoded, relative to the glTF file's directory.
void addExternalBuffers(const std::string& path, const json& root, Scene& scene) {
    if (!root.contains("buffers") || !root["buffers"].is_array()) return;
    const std::filesystem::path dir = std::filesystem::path(path).parent_path();
    for (const json& b : root["buffers"]) {
        if (!b.is_object() || !b.contains("uri") || !b["uri"].is_string()) continue;
        const std::string uri = b["uri"].get<std::string>();
        if (uri.empty() || uri.rfind("data:", 0) == 0) continue;
        for (const std::string& u : {uri, percentDecoded(uri)}) {
            const std::string file = (dir / u).string();
            if (std::find(scene.inputFiles.begin(), scene.inputFiles.end(), file) ==
                scene.inputFiles.end())
                scene.inputFiles.push_back(file);
        }
    }
}

}  // namespace

void readGltfLightsAndCameras(const std::string& path, const glm::dmat4& transform, Scene& scene) {
    json root;
    try {
        root = json::parse(gltfJsonText(path));
    } catch (const json::exception& e) {
        // Read before Assimp, whose message for malformed JSON is "No suitable reader found for
        // the file format" (a number beyond double, '1e400', included). nlohmann's message starts
        // with "[json.exception.parse_error.101] "; keep the rest, as scene_json.cpp does.
        const std::string what = e.what();
        const auto pos = what.find("] ");
        throw InputError(path + ": invalid glTF JSON: " +
                         (pos == std::string::npos ? what : what.substr(pos + 2)));
    }
    if (!root.is_object())
        throw InputError(path + ": invalid glTF JSON: the top level is not an object");
    const Reader r{path};
    addExternalBuffers(path, root, scene);
    if (!root.contains("nodes") || !root["nodes"].is_array()) return;
    const json& nodes = root["nodes"];
    std::vector<size_t> roots;
    if (root.contains("scenes") && root["scenes"].is_array() && !root["scenes"].empty()) {
        long si = r.index(root, "scene", root["scenes"].size(), "top level");
        if (si < 0) si = 0;  // no default scene: the first, as Assimp imports it
        const json& sc = root["scenes"][size_t(si)];
        if (sc.is_object() && sc.contains("nodes")) {
            if (!sc["nodes"].is_array())
                r.fail("scenes[" + std::to_string(si) + "].nodes is not an array");
            for (const json& n : sc["nodes"]) {
                if (!n.is_number_integer() || n.get<long long>() < 0 ||
                    size_t(n.get<long long>()) >= nodes.size())
                    r.fail("scenes[" + std::to_string(si) + "].nodes holds an invalid node index");
                roots.push_back(size_t(n.get<long long>()));
            }
        }
    }
    Walker w{r, root, transform, scene, std::vector<bool>(nodes.size(), false)};
    for (size_t n : roots) w.visit(n, glm::dmat4(1.0), 0);
}

}  // namespace vdb_bake
