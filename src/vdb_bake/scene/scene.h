// The scene: world-space triangles with materials (Material below), lights (emissive triangles,
// point, spot, directional, Blender's area lights and a constant environment) and named cameras.
//
// First stage of the pipeline (scene -> voxels -> photons -> cache -> image). Everything
// downstream reads this struct; nothing here knows about voxels or photons.
//
// Units: positions are in the scene's world units; `metersPerUnit` converts them to metres
// (the bundled Cornell box is in millimetres, metersPerUnit = 0.001). Emission is radiance in
// W/(sr m^2); point-light power is in W; spot intensity in W/sr; directional irradiance in W/m^2
// (perpendicular to the light); area-light power in W; environment radiance in W/(sr m^2).
// Directions are world space.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

namespace vdb_bake {

class SceneTextures;

/// A texture of a material (scene/texture.h reads it): an image file, or the compressed image
/// bytes embedded in a .glb. As a base colour its pixels are decoded to linear (sRGB-encoded
/// integer images, linear float images) and multiply Material::albedo; as a metallic-roughness
/// map they are data, never sRGB-decoded (Material::metallicRoughnessTexture).
struct TextureRef {
    /// Wrap modes per axis (glTF sampler / OIIO TextureOpt::Wrap).
    enum class Wrap : uint8_t { Repeat, Clamp, Mirror };
    std::string file;  ///< image file path; for an embedded image the name shown in messages
    /// The compressed image (PNG, JPEG) of an embedded texture, else null.
    std::shared_ptr<const std::string> embedded;
    std::string formatHint;  ///< file extension of the embedded image ("png", "jpg")
    Wrap wrapS = Wrap::Repeat, wrapT = Wrap::Repeat;
    uint64_t contentHash = 0;  ///< FNV-1a of the image file's bytes (or the embedded bytes)

    bool empty() const { return file.empty(); }
    bool operator==(const TextureRef& o) const {
        return file == o.file && contentHash == o.contentHash && wrapS == o.wrapS &&
               wrapT == o.wrapT;
    }
};

/// A surface material: a Principled-style model (materials/bsdf.h evaluates it) of a diffuse
/// (Lambert) base, a GGX specular layer (dielectric, F0 from the IOR), a metal lobe tinted by the
/// base colour and a smooth-glass transmission lobe. The defaults (metallic 0, specular 0,
/// transmission 0) are exactly a Lambert surface of reflectance `albedo`, as before these
/// parameters existed. Every surface is two-sided for shading; an emissive triangle emits only
/// from its front face (counter-clockwise winding, normal (v1-v0)x(v2-v0)).
struct Material {
    Material() = default;
    explicit Material(std::string n, const glm::vec3& a = glm::vec3(0.8f),
                      const glm::vec3& e = glm::vec3(0.0f))
        : name(std::move(n)), albedo(a), emission(e) {}

    std::string name;
    /// Base colour per channel, in [0, 1]: the diffuse reflectance of the Lambert base (the
    /// whole material when isLambert()), the metal's F0 tint, the glass's transmission tint.
    glm::vec3 albedo{0.8f};
    glm::vec3 emission{0.0f};  ///< emitted radiance, W/(sr m^2)
    /// Optional base-colour texture; the albedo at a point is albedo x texture(uv).
    TextureRef albedoTexture;
    /// Optional metallic-roughness map (glTF's metallicRoughnessTexture, linear data): at a point
    /// roughness = roughness x G and metallic = metallic x B. It shares the base colour's UVs
    /// (Scene::triangleUV). Read only when !isLambert(): a Lambert material's metallic factor is
    /// 0, so B x 0 cannot give it a metal lobe, and its roughness does not matter.
    TextureRef metallicRoughnessTexture;
    /// Optional emission texture (glTF's emissiveTexture, MTL map_Ke; sRGB-encoded for integer
    /// images, as a base colour): at a point the emitted radiance is emission x texel. It shares
    /// the base colour's UVs. Read only when isEmissive() (a zero factor emits nothing whatever
    /// the image).
    TextureRef emissionTexture;
    float metallic = 0.0f;  ///< [0, 1]: weight of the metal lobe (glTF metallicFactor)
    /// Perceptual roughness in [0, 1] of the specular, metal lobes; GGX alpha = roughness^2.
    float roughness = 0.5f;
    /// Specular level in [0, 1] (Blender's "Specular IOR Level"): the dielectric specular
    /// layer's F0 is 2 x specular x ((ior-1)/(ior+1))^2 (capped at 1); 0.5 gives the IOR's own
    /// F0; 0 = no specular layer (Lambert base only).
    float specular = 0.0f;
    float ior = 1.5f;           ///< index of refraction, >= 1 (specular F0 and the glass)
    float transmission = 0.0f;  ///< [0, 1]: weight of the smooth-glass lobe

    /// True when the albedo is textured (albedoTexture).
    bool isTextured() const { return !albedoTexture.empty(); }
    /// True when the metallic and roughness vary over the surface (see metallicRoughnessTexture).
    bool hasMetallicRoughnessMap() const {
        return !metallicRoughnessTexture.empty() && !isLambert();
    }
    bool isEmissive() const { return emission.x > 0.f || emission.y > 0.f || emission.z > 0.f; }
    /// True when the emission varies over the surface (see emissionTexture).
    bool hasEmissionMap() const { return !emissionTexture.empty() && isEmissive(); }
    /// True when a lookup needs the triangles' UVs (some texture is read).
    bool readsUVs() const { return isTextured() || hasMetallicRoughnessMap() || hasEmissionMap(); }
    /// True when the material scatters as a pure Lambert surface (no specular, metal or glass
    /// lobe): roughness and ior do not matter then.
    bool isLambert() const { return metallic == 0.f && specular == 0.f && transmission == 0.f; }
    bool operator==(const Material& o) const {
        return name == o.name && albedo == o.albedo && emission == o.emission &&
               albedoTexture == o.albedoTexture &&
               metallicRoughnessTexture == o.metallicRoughnessTexture &&
               emissionTexture == o.emissionTexture && metallic == o.metallic &&
               roughness == o.roughness && specular == o.specular && ior == o.ior &&
               transmission == o.transmission;
    }
};

/// An isotropic point light.
struct PointLight {
    glm::vec3 position{0.0f};  ///< world space
    glm::vec3 power{0.0f};     ///< emitted power per channel, W
    std::string name = {};     ///< for messages (glTF light or node name); may be empty
    /// Blender's radius, world units: 0 a point; more a light of that size (soft shadows,
    /// LightRadius below).
    float radius = 0.0f;
    /// With a radius, Blender's "soft falloff" (its default): the light is a disc of that radius
    /// facing each receiver; false: a sphere.
    bool softFalloff = true;
};

/// A spot light: a point light masked by a cone, with the smooth falloff of glTF's
/// KHR_lights_punctual between the inner and outer cone (spotFalloff below).
/// The shape of a spot light's edge (SpotProfile::falloff): glTF KHR_lights_punctual's
/// recommended t^2 between the inner and outer cones, or Blender's (Cycles': a smoothstep over
/// the band of cosines cos outer .. cos outer + (1 - cos outer) x blend).
enum class SpotCurve : uint8_t { Gltf, Blender };

struct SpotLight {
    std::string name;                        ///< for messages; may be empty
    glm::vec3 position{0.0f};                ///< world space
    glm::vec3 direction{0.0f, 0.0f, -1.0f};  ///< unit, world space: the cone's axis
    glm::vec3 intensity{0.0f};               ///< on the axis, W/sr per channel
    /// Half-angle of full intensity, radians (SpotCurve::Gltf; with Blender's curve the blend
    /// says where the edge begins and this is (1 - blend) x outerAngle, for reading only).
    float innerAngle = 0.0f;
    float outerAngle = 0.7853981634f;  ///< half-angle beyond which it is dark, radians
    SpotCurve curve = SpotCurve::Gltf;
    float blend = 0.0f;       ///< SpotCurve::Blender: Blender's spot blend, [0, 1]
    float radius = 0.0f;      ///< as PointLight::radius; the cone masks it
    bool softFalloff = true;  ///< as PointLight::softFalloff
};

/// A directional (sun) light from infinitely far away: parallel light, or with an angular
/// diameter (Blender's sun angle) a disc in the sky of uniform radiance E / (pi sin^2(angle/2)),
/// so that a surface facing it still receives E (its shadows get penumbrae). As in Blender it
/// is not seen by camera rays; glossy surfaces reflect its disc.
struct DirectionalLight {
    std::string name;                        ///< for messages; may be empty
    glm::vec3 direction{0.0f, -1.0f, 0.0f};  ///< unit, world space: the way the light travels
    glm::vec3 irradiance{0.0f};              ///< on a surface facing the light, W/m^2 per channel
    float angle = 0.0f;                      ///< angular diameter, radians, [0, pi]; 0 = parallel
};

/// The shape of an AreaLight (Blender's square and disk are a rectangle and an ellipse of
/// equal sides).
enum class AreaShape : uint8_t { Rectangle, Ellipse };

/// An area light as Blender's (Cycles'): a flat rectangle or ellipse centred on `position`
/// that emits from one side, along `direction` (Blender's local -Z), as a Lambertian surface
/// of radiance power / (pi x area) (area in m^2): all of `power` leaves it (Blender's spread of
/// 180 degrees). As in Blender by default it is not seen by camera rays; the light it sends is
/// (direct light, its reflections in glossy surfaces, its photons). It casts no shadow and
/// blocks no ray: it is not geometry.
struct AreaLight {
    std::string name;                        ///< for messages; may be empty
    glm::vec3 position{0.0f};                ///< the centre, world space
    glm::vec3 direction{0.0f, 0.0f, -1.0f};  ///< unit, world space: the side it lights
    /// Unit, perpendicular to direction: the light's local X, along which sizeX is measured
    /// (its local Y is cross(-direction, xAxis), as Blender's Z x X).
    glm::vec3 xAxis{1.0f, 0.0f, 0.0f};
    float sizeX = 1.0f, sizeY = 1.0f;  ///< full extents (an ellipse's diameters), world units
    AreaShape shape = AreaShape::Rectangle;
    glm::vec3 power{0.0f};  ///< emitted power per channel, W (Blender's power x colour)
    /// The emitting area, world units^2: sizeX sizeY, or pi/4 sizeX sizeY for an ellipse.
    double area() const;
};

/// A constant-colour environment (sky): radiance arriving from every direction at infinity.
struct EnvironmentLight {
    glm::vec3 radiance{0.0f};  ///< W/(sr m^2) per channel; zero = no environment
    bool present() const { return radiance.x > 0.f || radiance.y > 0.f || radiance.z > 0.f; }
};

/// Angular falloff of a spot light (glTF KHR_lights_punctual, "Inner and Outer Cone Angles":
/// the recommended smooth attenuation), for @p cosAngle the cosine of the angle to the axis:
/// t = clamp((cosAngle - cos outer) / (cos inner - cos outer), 0, 1), falloff = t^2; a step
/// at the outer cone when the two cones coincide.
float spotFalloff(float cosAngle, float cosInner, float cosOuter);

/// A spot light's falloff in the cosine mu of the angle to its axis, either curve (SpotCurve):
/// falloff(mu), its integral over the sphere (solidAngle) and a cosine drawn with density
/// proportional to it (sampleCosine: photons leave as the falloff says, all of equal power).
struct SpotProfile {
    SpotCurve curve = SpotCurve::Gltf;
    float cosInner = 1.f, cosOuter = 1.f;  ///< Gltf: the cones' cosines
    /// Blender: cosOuter and the band's width in mu, (1 - cos outer) x blend (0: a hard edge).
    float band = 0.f;
    /// glTF: spotFalloff(mu, cosInner, cosOuter). Blender (Cycles' spot_light_attenuation):
    /// smoothstep((mu - cos outer) / band), 3 t^2 - 2 t^3 clamped to [0, 1]; a step when band is 0.
    float falloff(float mu) const;
    /// Integral of falloff over the sphere, sr: glTF 2 pi [(1 - ci) + (ci - co) / 3], Blender
    /// 2 pi [(1 - co - band) + band / 2].
    double solidAngle() const { return solid; }
    double solid = 0.0;  ///< solidAngle(), computed by spotProfile
    /// A cosine in [cos outer, 1] with density proportional to falloff, from two uniform numbers.
    double sampleCosine(double u, double v) const;
};
SpotProfile spotProfile(const SpotLight& l);

/// Which image axis Camera::fovDegrees spans.
enum class FovAxis {
    Shorter,   ///< the shorter image axis (JSON scenes, --fov)
    Vertical,  ///< the image height, whatever the aspect (glTF `yfov`)
};

/// A pinhole camera (glm::lookAt convention).
struct Camera {
    std::string name;
    glm::vec3 eye{0.0f}, target{0.0f, 0.0f, -1.0f}, up{0.0f, 1.0f, 0.0f};
    float fovDegrees = 40.0f;  ///< full field of view along fovAxis
    FovAxis fovAxis = FovAxis::Shorter;
    /// Width / height the camera was made for (glTF `aspectRatio`); 0 = not given. Kept, not
    /// enforced: the image's aspect is --width / --height, and the fov keeps its axis.
    float aspectRatio = 0.0f;
};

/// Axis-aligned bounding box, world space.
struct Bounds {
    glm::dvec3 lo{1e300}, hi{-1e300};
    bool empty() const { return lo.x > hi.x; }
    void extend(const glm::dvec3& p);
    glm::dvec3 extent() const { return empty() ? glm::dvec3(0.0) : hi - lo; }
};

struct Scene {
    std::vector<glm::vec3> positions;                ///< world space
    std::vector<std::array<uint32_t, 3>> triangles;  ///< indices into positions, CCW = front
    std::vector<uint32_t> triangleMaterial;          ///< index into materials, one per triangle
    std::vector<Material> materials;
    /// Texture coordinates (u, v; v up, OpenGL/OBJ convention) of each triangle's corners, kept
    /// only when some material is textured (else empty: no memory for untextured scenes); NaN
    /// for a triangle whose mesh has none.
    std::vector<std::array<glm::vec2, 3>> triangleUV;
    /// Lightmap UVs (u, v; v up as triangleUV) of each triangle's corners: a glTF mesh's second
    /// UV set (TEXCOORD_1, what Blender's exporter writes for a second UV map), unless one of
    /// its material's textures reads that set. Kept only when some mesh has them (else empty);
    /// NaN for a triangle whose mesh has none. Only the export reads them (export/lightmap.h):
    /// not in contentHash, as they do not change the light.
    std::vector<std::array<glm::vec2, 3>> triangleLightmapUV;
    /// With triangleLightmapUV: per triangle, the object (index into lightmapObjects) whose
    /// lightmap it is drawn in, or kNoLightmap. An object is one instance of a mesh (a glTF
    /// node): its triangles share one UV space.
    std::vector<uint32_t> triangleLightmapObject;
    std::vector<std::string> lightmapObjects;  ///< the objects' names (the glTF nodes')
    static constexpr uint32_t kNoLightmap = 0xffffffffu;
    /// The opened textures (scene/texture.h, openSceneTextures); null when no material is
    /// textured.
    std::shared_ptr<const SceneTextures> textures;
    std::vector<PointLight> pointLights;
    std::vector<SpotLight> spotLights;
    std::vector<DirectionalLight> directionalLights;
    std::vector<AreaLight> areaLights;  ///< Blender's area lights (not emissive triangles)
    EnvironmentLight environment;
    std::vector<Camera> cameras;
    double metersPerUnit = 1.0;  ///< size of one world unit in metres
    std::string sourcePath;      ///< the file the scene was loaded from
    /// Every file read to build the scene (the scene file and the meshes it references), so a
    /// job can refuse to write over one of them.
    std::vector<std::string> inputFiles;
    size_t skippedDegenerate = 0;  ///< zero-area triangles dropped at import
    /// What the import left out on purpose, one line each naming the file (an orthographic
    /// glTF camera, a light's range): the scene job reports them as warnings.
    std::vector<std::string> importNotes;

    size_t triangleCount() const { return triangles.size(); }
    glm::vec3 vertex(size_t tri, int corner) const { return positions[triangles[tri][corner]]; }
    /// Unnormalised geometric normal (v1-v0)x(v2-v0); its length is twice the area.
    glm::dvec3 geometricNormal(size_t tri) const;
    Bounds bounds() const;
    const Camera* findCamera(const std::string& name) const;
    /// 64-bit hash (FNV-1a) of geometry, materials and lights: two scenes that light the same
    /// way hash the same. Cameras and the source path are not included. A textured material
    /// adds its texture's content hash (the image bytes, not its path) and its triangles' UVs.
    uint64_t contentHash() const;
};

/// 64-bit FNV-1a hash of @p n bytes (the content hash of a texture file).
uint64_t hashBytes(const void* data, size_t n);

/// Appends @p other to @p scene (materials re-indexed; environment radiances add).
void appendScene(Scene& scene, const Scene& other);

// Limits of a loaded scene (checkSceneLimits). Beyond them the float arithmetic downstream
// overflows silently: Embree's ray-triangle test multiplies three distances (~L^3 must stay
// below FLT_MAX ~3.4e38, so L < ~6e12 between a ray origin and a vertex; 1e11 per coordinate
// leaves a factor of ~2000), and the photon and render sums multiply the lights' power by
// kernel weights and geometry factors.

/// Largest |coordinate| of a vertex, point or spot light or camera, world units.
inline constexpr double kMaxWorldCoordinate = 1e11;
inline constexpr const char* kMaxWorldCoordinateText = "1e11";
/// meters_per_unit range: micrometre to 1000 km units.
inline constexpr double kMinMetersPerUnit = 1e-6, kMaxMetersPerUnit = 1e6;
/// What a meters_per_unit outside that range is told (the JSON scene, Scene.from_arrays).
inline constexpr const char* kMetersPerUnitRange =
    "must be in [1e-06, 1e+06] (micrometre to 1000 km units)";
/// Largest emitted radiance of a material, W/(sr m^2), and largest total emitted power of the
/// scene (emissive triangles and point lights, per channel, summed in double), W.
inline constexpr double kMaxEmission = 1e30, kMaxTotalPower = 1e30;

/// Largest spot intensity, W/sr, directional irradiance, W/m^2, environment radiance,
/// W/(sr m^2).
inline constexpr double kMaxIntensity = 1e30, kMaxIrradiance = 1e30, kMaxRadiance = 1e30;

/// Throws InputError naming @p scene.sourcePath when the scene breaks a limit above: a point
/// or spot light beyond kMaxWorldCoordinate, non-finite or negative power, intensity,
/// irradiance, radiance or emission, a direction that is not finite and non-zero, spot cone
/// angles outside 0 <= inner <= outer <= pi/2 (outer > 0), an emission or a total power beyond
/// the limits (the message names the material or light and the value), meters_per_unit out of
/// range.
void checkSceneLimits(const Scene& scene);

/// The scene's bounding sphere (of its triangles), world units: centre and radius, the radius
/// slightly enlarged so every triangle lies strictly inside. The directional and environment
/// lights send their photons from discs of this radius (scene/lights.h).
struct BoundingSphere {
    glm::dvec3 centre{0.0};
    double radius = 0.0;
};
BoundingSphere boundingSphere(const Scene& scene);

/// Power a spot light of unit intensity emits, W per W/sr: the solid-angle integral of its
/// falloff, 2 pi [(1 - cos inner) + (cos inner - cos outer) / 3] (glTF's curve;
/// spotProfile(l).solidAngle() for either).
double spotSolidAngle(float innerAngle, float outerAngle);

/// A sun of angular diameter @p angle sends 2 / (1 + cos(angle / 2)) times E_perp pi R^2
/// through its photon disc (each direction of its cone passes L dw pi R^2, L = E_perp / (pi
/// sin^2(angle / 2)), over the cone's 2 pi (1 - cos(angle / 2))); 1 for a parallel sun.
double sunSpreadFactor(float angle);

/// Total emitted power per channel, W: emissive triangles (pi * emission * area, front faces),
/// point lights, spot lights (intensity * spotSolidAngle), area lights, and the power the
/// directional and environment lights send through the bounding sphere (E * pi R^2 and L * 4 pi^2
/// R^2, R in metres; a sun's times sunSpreadFactor), in double.
glm::dvec3 totalEmittedPower(const Scene& scene);

}  // namespace vdb_bake
