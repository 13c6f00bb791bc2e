# Open Job Description template of a vdb_bake farm bake (issue #18): the same shape as
# scripts/farm/slurm/submit.sh - step Shard runs K tasks, task I (1 ... K) tracing photons
# [floor((I-1)*N/K), floor(I*N/K)) into OutDir/shard_(I-1).vdbshard, and step Merge, which depends
# on every task of Shard, sums them exactly into OutDir/bake.vdb (docs/USER_GUIDE.md, "A farm bake
# on Slurm"). For a scheduler that runs Open Job Description (e.g. AWS Deadline Cloud).
# Checked with `openjd check` and run locally with `openjd run ... --step Merge --run-dependencies`
# (openjd-cli from PyPI): 3 shards of the Cornell box merged into grids bit-identical to one bake.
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
- name: Shard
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
          --shard '{{Param.OutDir}}'/shard_$i.vdbshard {{Param.BakeArgs}}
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
        exec '{{Param.VdbBake}}' merge "${shards[@]}" -o '{{Param.OutDir}}'/bake.vdb {{Param.MergeArgs}}
