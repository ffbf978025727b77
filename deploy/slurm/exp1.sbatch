#!/bin/bash
# Experiment 1 as a Slurm job array: one array task per shard, each running a deterministic slice of the
# scene sweeps (`dsr exp1 --shard I/N`, I = SLURM_ARRAY_TASK_ID). Submit with deploy/slurm/submit.sh, which
# calibrates once first and merges after every task succeeded; or by hand:
#
#   sbatch --array=0-$((N-1)) --export=ALL,N=$N,OUT=$OUT deploy/slurm/exp1.sbatch
#
# Every task must get the same experiment arguments (EXP1_ARGS): `dsr merge` refuses shards whose
# configurations differ, and names the argument.
#SBATCH --job-name=dsr-exp1
#SBATCH --cpus-per-task=4
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --output=%x-%A_%a.out

set -euo pipefail
: "${N:?set N, the number of shards (= the array size)}"
: "${OUT:?set OUT, a directory on a shared file system}"
DSR="${DSR:-dsr}"                      # the dsr binary (cargo build --release: target/release/dsr)
EXP1_ARGS="${EXP1_ARGS:-}"              # e.g. "--scenes 40 --frames 300 --seed 1"
I="${SLURM_ARRAY_TASK_ID:?run as an array job (--array=0-N-1)}"

export RAYON_NUM_THREADS="${SLURM_CPUS_PER_TASK:-4}"
# shellcheck disable=SC2086  # EXP1_ARGS is a word list on purpose
"$DSR" exp1 --shard "$I/$N" --out "$OUT/shard-$I" \
    --calibration-file "$OUT/calibration/kinect1_device_0.toml" $EXP1_ARGS
