#!/bin/bash
# A study as a Slurm job array: task I of N runs shard I/N of the study's
# cases into its own directory; a dependent job merges the shards.
#
#   sbatch --array=1-16 examples/slurm/sweep.sbatch studies/robustness-paper.toml out/robustness-paper
#   sbatch --dependency=afterok:<JOBID> examples/slurm/merge.sbatch out/robustness-paper
#
# A task that is killed (time limit, pre-emption, a node lost) is simply
# resubmitted, giving the shard count N as a third argument (an array of
# the one index I has SLURM_ARRAY_TASK_COUNT=1):
#
#   sbatch --array=3 examples/slurm/sweep.sbatch studies/robustness-paper.toml out/robustness-paper 16
#
# The rerun skips the cases its shard already recorded and drops a
# half-written record. Every case is a pure function of the study file and
# its id, so the merged table is the same, byte for byte, as `railwear
# sweep` run on one machine (scripts/slurm-local.sh checks both under a
# one-node Slurm: `make slurm-check`).
#
# Needs `railwear` on PATH on the nodes (`cargo install --path crates/cli`)
# and the output directory on a file system all nodes share.
#SBATCH --job-name=railwear-sweep
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail

usage="usage: sbatch --array=1-N sweep.sbatch STUDY.toml OUTDIR [N]"
study=${1:?$usage}
out=${2:?$usage}
: "${SLURM_ARRAY_TASK_ID:?submit as a job array: sbatch --array=1-N ...}"
: "${SLURM_ARRAY_TASK_COUNT:?submit as a job array: sbatch --array=1-N ...}"
# Shard I of N is the cases with id = I - 1 mod N, so the array ids must be
# 1..N: N is the third argument (a resubmitted task) or the array's size.
if [ $# -ge 3 ]; then
    n=$3
    if ! [[ $n =~ ^[1-9][0-9]*$ ]] || [ "$SLURM_ARRAY_TASK_ID" -lt 1 ] || [ "$SLURM_ARRAY_TASK_ID" -gt "$n" ]; then
        echo "error: array index ${SLURM_ARRAY_TASK_ID} is not a shard of N=$n" >&2
        exit 2
    fi
else
    n=$SLURM_ARRAY_TASK_COUNT
    if [ "${SLURM_ARRAY_TASK_MIN:-1}" != 1 ] || [ "${SLURM_ARRAY_TASK_MAX:-$n}" != "$n" ]; then
        echo "error: submit with --array=1-N (got ${SLURM_ARRAY_TASK_MIN:-?}-${SLURM_ARRAY_TASK_MAX:-?});" \
            "a resubmitted task gives N as a third argument" >&2
        exit 2
    fi
fi
shard="${SLURM_ARRAY_TASK_ID}/$n"
exec railwear sweep --study "$study" --shard "$shard" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" --out "$out/shard-${SLURM_ARRAY_TASK_ID}"
