#!/bin/bash
# Merges the shards of examples/slurm/sweep.sbatch into OUTDIR/table.csv and
# OUTDIR/summary.md; fails (and writes nothing) if a case is missing or
# recorded twice, naming the cases.
#
#   sbatch --dependency=afterok:<JOBID> examples/slurm/merge.sbatch out/robustness-paper
#SBATCH --job-name=railwear-sweep-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:10:00
set -euo pipefail
out=${1:?usage: sbatch merge.sbatch OUTDIR}
exec railwear sweep-merge "$out"/shard-* --out "$out"
