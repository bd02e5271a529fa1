#!/bin/bash
# A study as a Slurm job array: task I of N runs shard I/N of the study's
# cases into its own directory; a dependent job merges the shards.
#
#   sbatch --array=1-16 examples/slurm/sweep.sbatch studies/robustness-paper.toml out/robustness-paper
#   sbatch --dependency=afterok:<JOBID> examples/slurm/merge.sbatch out/robustness-paper
#
# A task that is killed (time limit, pre-emption, a node lost) is simply
# resubmitted (`sbatch --array=<I> ...`): the rerun skips the cases its
# shard already recorded and drops a half-written record. Every case is a
# pure function of the study file and its id, so the merged table is the
# same, byte for byte, as `railwear sweep` run on one machine.
#
# Needs `railwear` on PATH on the nodes (`cargo install --path crates/cli`)
# and the output directory on a file system all nodes share.
#SBATCH --job-name=railwear-sweep
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail

study=${1:?usage: sbatch --array=1-N sweep.sbatch STUDY.toml OUTDIR}
out=${2:?usage: sbatch --array=1-N sweep.sbatch STUDY.toml OUTDIR}
: "${SLURM_ARRAY_TASK_ID:?submit as a job array: sbatch --array=1-N ...}"
: "${SLURM_ARRAY_TASK_COUNT:?submit as a job array: sbatch --array=1-N ...}"
# Array ids must be 1..N: shard I of N is the cases with id = I - 1 mod N.
if [ "${SLURM_ARRAY_TASK_MIN:-1}" != 1 ] || [ "${SLURM_ARRAY_TASK_MAX:-$SLURM_ARRAY_TASK_COUNT}" != "$SLURM_ARRAY_TASK_COUNT" ]; then
    echo "error: submit with --array=1-N (got ${SLURM_ARRAY_TASK_MIN}-${SLURM_ARRAY_TASK_MAX})" >&2
    exit 2
fi
shard="${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT}"
exec railwear sweep --study "$study" --shard "$shard" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" --out "$out/shard-${SLURM_ARRAY_TASK_ID}"
