#!/bin/sh
# A gaitpred sweep as a Slurm job array: each array task runs one shard of the plan into the
# same sweep directory (on a file system all nodes see); a merge job then builds sweep.csv and
# the gait map. Submit from the project root, after `cargo build --release -p gaitpred-cli`:
#
#   sbatch --array=1-4 scripts/sweep.sbatch out/sweep --speeds 0.6,0.9,1.2,1.5,1.8 \
#       --gravities earth,mars,moon --gaits any,walk,run
#   sbatch --dependency=afterany:<array job id> --wrap "target/release/gaitpred sweep merge out/sweep"
#
# Every task gets the same arguments; the shard comes from the array (task I of N). A rerun
# of the same array skips the cells that are done.
#SBATCH --job-name=gaitpred-sweep
#SBATCH --cpus-per-task=2
#SBATCH --output=slurm-%A_%a.out
set -eu
dir=$1
shift
exec target/release/gaitpred sweep --out "$dir" \
    --shard "${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT}" --no-figures "$@"
