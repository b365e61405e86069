#!/bin/sh
# A gaitpred sweep as a Slurm job array: each array task runs one shard of the plan into the
# same sweep directory (on a file system all nodes see); a merge job then builds sweep.csv and
# the gait map. Submit from the project root, after `cargo build --release -p gaitpred-cli`:
#
#   sbatch --array=1-4 scripts/sweep.sbatch out/sweep --speeds 0.6,0.9,1.2,1.5,1.8 \
#       --gravities earth,mars,moon --gaits any,walk,run
#   sbatch --dependency=afterany:<array job id> --wrap "target/release/gaitpred sweep merge out/sweep"
#
# Every task gets the same arguments; the shard comes from the array: task I of N, with N =
# $SHARDS if set, else the array's task count. Use --array=1-N. To rerun some tasks of an
# N-shard sweep, give N: `SHARDS=4 sbatch --array=3 scripts/sweep.sbatch ...` (cells that are
# done are skipped).
#SBATCH --job-name=gaitpred-sweep
#SBATCH --cpus-per-task=2
#SBATCH --output=slurm-%A_%a.out
set -eu
dir=$1
shift
shards=${SHARDS:-$SLURM_ARRAY_TASK_COUNT}
exec target/release/gaitpred sweep --out "$dir" \
    --shard "${SLURM_ARRAY_TASK_ID}/${shards}" --no-figures "$@"
