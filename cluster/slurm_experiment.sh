#!/bin/bash
# The experiment on a Slurm cluster: a job array, one shard per task, then one merge.
#
#   sbatch --array=1-8 cluster/slurm_experiment.sh            # 8 shards of the same trials
#   scripts/whereami experiment merge out/shards/* --out out/merged   # when all have ended
#
# Each task runs the i-th of n disjoint slices of one seeded trial list (--shard i/n, i from
# SLURM_ARRAY_TASK_ID, n from SLURM_ARRAY_TASK_COUNT), so the merged report equals one
# unsharded run's. EXPERIMENT_ARGS sets the experiment (the same for every task!):
#   sbatch --array=1-8 --export=ALL,EXPERIMENT_ARGS="--scenario random --trials 200" ...
# Nodes need Debian 12 and this checkout on a shared file system; the first run of
# scripts/whereami on a node installs packages (root or sudo) and builds.
#SBATCH --job-name=whereami-experiment
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=04:00:00
#SBATCH --output=out/shards/slurm-%A_%a.log
set -euo pipefail
: "${SLURM_ARRAY_TASK_ID:?run me with sbatch --array=1-N}"
: "${SLURM_ARRAY_TASK_COUNT:?run me with sbatch --array=1-N}"
cd "${SLURM_SUBMIT_DIR:-$(dirname "$0")/..}"
# Slurm's array indices may start anywhere (--array=0-7 or 1-8): count from the minimum.
i=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-1} + 1))
# shellcheck disable=SC2086
exec scripts/whereami experiment ${EXPERIMENT_ARGS:---robot both --scenario paper --trials 100} \
  --jobs "${SLURM_CPUS_PER_TASK:-2}" --shard "$i/$SLURM_ARRAY_TASK_COUNT" \
  --out "out/shards/shard_$i"
