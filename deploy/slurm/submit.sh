#!/bin/bash
# Submits experiment 1 on Slurm: a calibration job, the shard array after it, and a merge job after every array
# task succeeded (afterok). Usage:
#
#   N=10 OUT=/shared/exp1 DSR=$PWD/target/release/dsr bash deploy/slurm/submit.sh
#
# Results: $OUT/merged/{results.jsonl,manifest.json,report.html,plots/}. A failed task can be rerun alone
# (sbatch --array=<I> ...) and the merge resubmitted; `dsr merge` reports a missing or duplicated shard. To look
# at what finished meanwhile: `dsr merge --allow-missing $OUT/partial $OUT/shard-*` (the report says PARTIAL).
set -euo pipefail
: "${N:?set N, the number of shards}"
: "${OUT:?set OUT, a directory on a shared file system}"
DSR="${DSR:-dsr}"
HERE="$(cd "$(dirname "$0")" && pwd)"
mkdir -p "$OUT/calibration"

# One calibration of the robot's Kinect for all shards (shards only read it).
calib=$(sbatch --parsable --job-name=dsr-exp1-calib --cpus-per-task=4 --time=00:30:00 \
    --wrap "$DSR calibrate --device-seed 0 --out $OUT/calibration/kinect1_device_0.toml")
array=$(sbatch --parsable --dependency=afterok:"$calib" --array=0-$((N - 1)) \
    --export=ALL,N="$N",OUT="$OUT",DSR="$DSR" "$HERE/exp1.sbatch")
shards=$(for i in $(seq 0 $((N - 1))); do printf '%s ' "$OUT/shard-$i"; done)
merge=$(sbatch --parsable --dependency=afterok:"$array" --job-name=dsr-exp1-merge --time=00:20:00 \
    --wrap "$DSR merge $OUT/merged $shards")
echo "calibration $calib, shards $array (0-$((N - 1))), merge $merge -> $OUT/merged/report.html"
