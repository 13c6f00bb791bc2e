// Loading the scene a job works on, with its report: the `load` stage, the scene's summary as a
// detail line and a warning for degenerate triangles dropped at import.
//
// Pipeline position: the first step of every job that reads a scene (pipeline/job.h).
#pragma once

#include <string>

#include "vdb_bake/pipeline/job.h"
#include "vdb_bake/scene/scene.h"

namespace vdb_bake {

/// loadScene(@p path) (scene/import.h), reported through @p context. Throws like loadScene.
Scene loadSceneJob(const std::string& path, const JobContext& context = {});

}  // namespace vdb_bake
