# Open Job Description template of a vdb_bake farm bake (issues #18, #33): the same shape as
# scripts/farm/slurm/submit.sh - step Voxelize writes the scene's unlit cache OutDir/voxels.vdb
# once (with GridArgs), step Shard, after it, runs K tasks, task I (1 ... K) tracing photons
# [floor((I-1)*N/K), floor(I*N/K)) into OutDir/shard_(I-1).vdbshard baking into those voxels, and
# step Merge, which depends on every task of Shard, sums them exactly into OutDir/bake.vdb, into
# the same voxels (docs/USER_GUIDE.md, "A farm bake on Slurm"). For a scheduler that runs Open Job
# Description (e.g. AWS Deadline Cloud). The grid options go in GridArgs, not BakeArgs (a
# --resolution in BakeArgs that differs from the voxels' is refused by every shard, by name).
# Checked with `openjd check` and run locally with `openjd run ... --step Merge
# --run-dependencies -p "GridArgs=--resolution 24" ...` (openjd-cli 0.8.0 from PyPI, 2026-12-25): the
# voxelization, 3 shards of the Cornell box and the merge (5 chunks), grids bit-identical to one
# bake (vdb_grid_compare: 40 grids identical).
specificationVersion: 'jobtemplate-2023-09'
name: vdb_bake farm bake
parameterDefinitions:
- name: Scene
  type: PATH
  objectType: FILE
  dataFlow: IN
  description: The scene file (.json, .obj, ...), at the same path on every worker.
- name: OutDir
  type: PATH
  objectType: DIRECTORY
  dataFlow: OUT
  description: Where the shards and bake.vdb go; shared by every worker.
- name: Shards
  type: INT
  minValue: 1
  maxValue: 100000
  default: 4
  description: Number of shards (tasks of step Shard).
- name: GridArgs
  type: STRING
  default: ""
  description: The voxel grid of `vdb_bake voxelize` (--resolution R or --voxel-size V; empty = 256).
- name: BakeArgs
  type: STRING
  default: "--photons 1e6"
  description: Options of `vdb_bake bake` shared by every shard (--photons, --seed, --resolution, ...).
- name: MergeArgs
  type: STRING
  default: ""
  description: Options of `vdb_bake merge` (--mip-levels, --half, ...).
- name: VdbBake
  type: STRING
  default: vdb_bake
  description: The vdb_bake executable (a name on PATH or an absolute path).
steps:
- name: Voxelize
  script:
    actions:
      onRun:
        command: bash
        args: ["{{Task.File.Run}}"]
    embeddedFiles:
    - name: Run
      type: TEXT
      data: |
        set -euo pipefail
        mkdir -p '{{Param.OutDir}}'
        exec '{{Param.VdbBake}}' voxelize '{{Param.Scene}}' -o '{{Param.OutDir}}'/voxels.vdb \
          {{Param.GridArgs}}
- name: Shard
  dependencies:
  - dependsOn: Voxelize
  parameterSpace:
    taskParameterDefinitions:
    - name: Index
      type: INT
      # Range expressions have no arithmetic: tasks are 1 ... K, shard indices 0 ... K-1.
      range: "1-{{Param.Shards}}"
  script:
    actions:
      onRun:
        command: bash
        args: ["{{Task.File.Run}}"]
    embeddedFiles:
    - name: Run
      type: TEXT
      data: |
        set -euo pipefail
        i=$(( {{Task.Param.Index}} - 1 ))
        mkdir -p '{{Param.OutDir}}'
        exec '{{Param.VdbBake}}' bake '{{Param.Scene}}' --shard-index "$i/{{Param.Shards}}" \
          --shard '{{Param.OutDir}}'/shard_$i.vdbshard --voxels '{{Param.OutDir}}'/voxels.vdb \
          {{Param.BakeArgs}}
- name: Merge
  dependencies:
  - dependsOn: Shard
  script:
    actions:
      onRun:
        command: bash
        args: ["{{Task.File.Run}}"]
    embeddedFiles:
    - name: Run
      type: TEXT
      data: |
        set -euo pipefail
        shards=()
        for ((i = 0; i < {{Param.Shards}}; i++)); do
          shards+=('{{Param.OutDir}}'/shard_$i.vdbshard)
        done
        exec '{{Param.VdbBake}}' merge "${shards[@]}" -o '{{Param.OutDir}}'/bake.vdb \
          --voxels '{{Param.OutDir}}'/voxels.vdb {{Param.MergeArgs}}
