#!/usr/bin/env bash
# Reproduces the models shipped in src/uavpatrol/assets (see docs/model-card.md):
# simulator footage -> auto-labels (never simulator truth) -> UAVPatrolNet and the baselines.
# About 1.5 hours on a 2-core CPU. Every step resumes when run again.
set -euo pipefail
cd "$(dirname "$0")/.."
U=.venv/bin/uavpatrol
COMMON=(--batch-size 32 --val-fraction 0.15 --no-progress)

# 18 training recordings (world seeds 10-27), 4 held-out test recordings (seeds 1000-1003).
$U dataset build --worlds 10-27 --frames 900 --altitudes 50,60,70,60 --pitches 0,0,0,15 --out runs/data/train
$U dataset build --worlds 1000-1003 --held-out --frames 900 --seed 500 --out runs/data/test

# UAVPatrolNet at deployment size: 10 epochs at lr 1e-3 on every 3rd frame, then 6 at 3e-4 on every 2nd.
$U train --data runs/data/train/*/labeled --model uavpatrolnet --model-arg head_channels=16 \
    --model-arg "direction_hidden=[256,100]" --model-arg translation_hidden=256 \
    --out runs/models/uavpatrolnet --epochs 10 --lr 1e-3 --frame-step 3 --threads 2 --seed 0 "${COMMON[@]}"
$U train --data runs/data/train/*/labeled --model uavpatrolnet --init runs/models/uavpatrolnet \
    --out runs/models/uavpatrolnet-ft --epochs 6 --lr 3e-4 --frame-step 2 --threads 2 --seed 1 "${COMMON[@]}"

# Baselines on the same data.
$U train --data runs/data/train/*/labeled --model dronet --out runs/models/dronet \
    --epochs 10 --lr 1e-3 --frame-step 3 --threads 1 --seed 0 "${COMMON[@]}"
$U train --data runs/data/train/*/labeled --model dronet --init runs/models/dronet --out runs/models/dronet-ft \
    --epochs 6 --lr 3e-4 --frame-step 2 --threads 1 --seed 1 "${COMMON[@]}"
# TrailNet diverged at lr 1e-3 after epoch 2; its best (epoch 2) is fine-tuned at 3e-4.
$U train --data runs/data/train/*/labeled --model trailnet --out runs/models/trailnet \
    --epochs 2 --lr 1e-3 --frame-step 3 --threads 1 --seed 0 "${COMMON[@]}"
$U train --data runs/data/train/*/labeled --model trailnet --init runs/models/trailnet --out runs/models/trailnet-ft \
    --epochs 5 --lr 3e-4 --frame-step 3 --threads 1 --seed 1 "${COMMON[@]}"

for m in uavpatrolnet dronet trailnet; do
  $U export --model runs/models/$m-ft --out src/uavpatrol/assets/$m.onnx
done
cp runs/models/uavpatrolnet-ft/best.pt src/uavpatrol/assets/uavpatrolnet.pt
$U evaluate --data runs/data/test/*/labeled --models runs/models/uavpatrolnet-ft runs/models/dronet-ft \
    runs/models/trailnet-ft --out runs/eval --overlays 4
