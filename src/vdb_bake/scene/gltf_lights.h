// Lights (KHR_lights_punctual) and cameras of a glTF 2.0 file, read from its JSON.
//
// Scene stage, beside the Assimp mesh import (import.cpp). Assimp 5.2 parses both, but loses
// what vdb_bake needs, so they are read from the glTF JSON (the .gltf file, or the JSON chunk
// of a .glb) with nlohmann-json instead:
//  * a camera's aiCamera::mHorizontalFOV is yfov * aspectRatio (neither glTF's vertical angle
//    nor a horizontal one, 2 atan(aspect tan(yfov / 2)), and not the half-angle Assimp's
//    header documents), so yfov is read here;
//  * a camera's mPosition is its node's translation although the node transform holds it too:
//    aiProcess_PreTransformVertices (which import.cpp needs) then moves the camera twice;
//  * a light or camera that several nodes use comes out once (aiScene keeps one per glTF
//    light or camera, named after the last node).
// The scene's default node hierarchy is walked (`scene`, else scene 0) with each node's
// matrix or translation * rotation * scale; a light shines along its node's -Z, a camera looks
// along -Z with +Y up.
//
// Units: glTF lights are photometric (point and spot intensity in candela = lm/sr, directional
// in lux = lm/m^2); vdb_bake's are radiometric. Converted with 683 lm/W, which inverts what
// Blender's glTF exporter writes in its default lighting mode ("Standard", 'SPEC'): a point or
// spot of Blender power P W exports P / (4 pi) * 683 cd, a sun of strength S W/m^2 exports
// S * 683 lux. So: point power = 4 pi * cd / 683 W, spot intensity = cd / 683 W/sr (a Blender
// spot is a point light of power P masked by its cone), sun irradiance = lux / 683 W/m^2. The
// light's `color` multiplies the intensity per channel. docs/SCENE_FORMAT.md has the table.
#pragma once

#include <string>

#include <glm/mat4x4.hpp>

#include "vdb_bake/scene/scene.h"

namespace vdb_bake {

/// Luminous efficacy assumed when converting glTF's photometric units, lm/W (Blender's
/// PBR_WATTS_TO_LUMENS: the SI candela's 683 lm/W at 555 nm).
inline constexpr double kLumensPerWatt = 683.0;

/// The glTF JSON text of @p path: the whole file for .gltf, the first chunk of a .glb.
/// Throws InputError naming the file when a .glb's first chunk is not JSON.
std::string gltfJsonText(const std::string& path);

/// Appends the lights and perspective cameras of glTF file @p path (node transforms applied,
/// then @p transform, world = transform * node world * local) to @p scene. Throws InputError
/// naming the file and the light or camera for an unsupported light type, a malformed value
/// (non-finite, negative intensity, cone angles outside 0 <= inner <= outer <= pi/2, yfov
/// outside (0, pi) or, as the float degrees the camera keeps, outside (0, 180)) or a node
/// hierarchy with a cycle. An orthographic camera is skipped with a
/// note in Scene::importNotes; a light's `range` is ignored (noted too: vdb_bake's lights fall
/// off as 1/d^2 to any distance).
/// Also appends the files of the glTF's external buffers (`buffers[].uri`, as written and
/// percent-decoded, relative to @p path's directory) to Scene::inputFiles, so that no output
/// replaces one.
void readGltfLightsAndCameras(const std::string& path, const glm::dmat4& transform, Scene& scene);

}  // namespace vdb_bake
