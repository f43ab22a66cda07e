#!/usr/bin/env bash
# Scaling pairs on this box: build (1 shard alone vs 2 shards at once) and training (1 vs 2 accelerate processes).
set -euo pipefail
export OMP_NUM_THREADS=1 HF_HUB_OFFLINE=1
BIN=/work/main/.venv/bin
cd /tmp/scale && rm -rf b1 b2_0 b2_1 ds_train t1 t2
echo "loadavg before: $(cat /proc/loadavg)"
B="--repo-id local/scale --maps procedural --max-steps 200 --workers 1 --seed 0 --no-progress"
# 1 shard: 4 episodes in one process. 2 shards at once: 8 episodes split 0/2, 1/2 (4 each), run concurrently.
t0=$(date +%s.%N); nice -n 10 $BIN/lerobot-matt build-dataset $B --root b1 --episodes 4 > b1.log 2>&1; t1=$(date +%s.%N)
nice -n 10 $BIN/lerobot-matt build-dataset $B --root b2_0 --episodes 8 --shard 0/2 > b2_0.log 2>&1 &
nice -n 10 $BIN/lerobot-matt build-dataset $B --root b2_1 --episodes 8 --shard 1/2 > b2_1.log 2>&1 &
wait; t2=$(date +%s.%N)
f1=$(python3 -c "import json;print(json.load(open('b1/meta/matt_build.json'))['frames'])")
f2=$(python3 -c "import json;print(sum(json.load(open(f'b2_{i}/meta/matt_build.json'))['frames'] for i in (0,1)))")
python3 -c "w1=$t1-$t0; w2=$t2-$t1; a=$f1/w1; b=$f2/w2; print(f'BUILD 1 shard: {$f1} frames {w1:.1f} s {a:.1f} frames/s | 2 shards at once: {$f2} frames {w2:.1f} s {b:.1f} frames/s | ratio {b/a:.2f}')"
echo "loadavg after build: $(cat /proc/loadavg)"
# Training: same per-process batch (8) and steps (30); samples/s from LeRobot's own smp/s (steps 11..30).
nice -n 10 $BIN/lerobot-matt build-dataset $B --root ds_train --episodes 4 --max-steps 100 > ds.log 2>&1
T="--policy.type=matt_diff --policy.device=cpu --policy.push_to_hub=false --dataset.repo_id=local/scale --dataset.root=ds_train --steps=30 --batch_size=8 --num_workers=0 --log_freq=1 --save_checkpoint=false --wandb.enable=false"
A="--num_machines=1 --mixed_precision=no --dynamo_backend=no"
nice -n 10 $BIN/accelerate launch --num_processes=1 $A $BIN/lerobot-train $T --output_dir=t1 > t1.log 2>&1
nice -n 10 $BIN/accelerate launch --multi_gpu --num_processes=2 $A $BIN/lerobot-train $T --output_dir=t2 > t2.log 2>&1
python3 - <<'PY'
import re
def sps(path):
    v=[float(m.group(2)) for m in re.finditer(r"step:(\d+) .*?smp/s:([\d.]+)", open(path).read()) if int(m.group(1))>10]
    return sum(v)/len(v)
a,b=sps("/tmp/scale/t1.log"),sps("/tmp/scale/t2.log")
print(f"TRAIN 1 process: {a:.1f} samples/s | 2 processes: {b:.1f} samples/s | ratio {b/a:.2f}")
PY
echo "loadavg after: $(cat /proc/loadavg)"
