#!/usr/bin/env bash
# Reproduces the models shipped in src/uavpatrol/assets (see docs/model-card.md):
# simulator footage -> auto-labels (never simulator truth) -> UAVPatrolNet and the baselines.
# About 6.5 hours on a 2-core CPU (data ~2 h, UPN+DroNet ~2.5 h, UPN steps 3-5 ~13 + 15 + 25 min, TrailNet ~40 min). Every
# step resumes when run again. TrailNet is still the earlier run on the first 18 recordings.
set -euo pipefail
cd "$(dirname "$0")/.."
U=.venv/bin/uavpatrol
COMMON=(--batch-size 32 --val-fraction 0.15 --no-progress)

# 18 training recordings (world seeds 10-27), 40 that start 10-30 m before a junction
# (seeds 28-67), 4 held-out test recordings (seeds 1000-1003).
$U dataset build --worlds 10-27 --frames 900 --altitudes 50,60,70,60 --pitches 0,0,0,15 --out runs/data/train
$U dataset build --worlds 28-67 --frames 900 --junctions --seed 100 --altitudes 50,60,70,60 --pitches 0,0,0,15 \
    --out runs/data/train-j
$U dataset build --worlds 1000-1003 --held-out --frames 900 --seed 500 --out runs/data/test
DATA=(runs/data/train/*/labeled runs/data/train-j/*/labeled)

# UAVPatrolNet at deployment size and DroNet, by the same recipe (run side by side, one
# thread each, ~2.5 h on 2 cores): 7 epochs of a 10-epoch cosine schedule at lr 1e-3 on
# every 2nd frame, direction-balanced sampling (--balance 0.5), no rotation; then 6 epochs
# (cosine from 5e-4) with rotation augmentation (+-12 deg) from the last weights.
STEP1=(--batch-size 32 --val-fraction 0.15 --frame-step 2 --epochs 10 --lr 1e-3 --lr-schedule cosine
        --balance 0.5 --max-rotation 0 --threads 1 --seed 0 --no-progress)
STEP2=(--batch-size 32 --val-fraction 0.15 --frame-step 2 --epochs 6 --lr 5e-4 --lr-schedule cosine
        --balance 0.5 --max-rotation 12 --threads 1 --seed 1 --no-progress)
UPN_ARGS=(--model-arg head_channels=16 --model-arg "direction_hidden=[256,100]" --model-arg translation_hidden=256)
# Step 1 was stopped after epoch 7 (last.pt) to make time for step 2; a run of all 10
# epochs is the reproducible choice when time allows.
$U train --data "${DATA[@]}" --model uavpatrolnet "${UPN_ARGS[@]}" --out runs/models2/uavpatrolnet "${STEP1[@]}" &
$U train --data "${DATA[@]}" --model dronet --out runs/models2/dronet "${STEP1[@]}" &
wait
$U train --data "${DATA[@]}" --model uavpatrolnet --init runs/models2/uavpatrolnet/last.pt \
    --out runs/models2/uavpatrolnet-rot "${STEP2[@]}" &
$U train --data "${DATA[@]}" --model dronet --init runs/models2/dronet/last.pt \
    --out runs/models2/dronet-rot "${STEP2[@]}" &
wait

# UAVPatrolNet step 3: 32 walks that start 5-20 m before a sharp
# bend (seeds 300-331) and 24 junction walks that go straight on wherever a road does (seeds
# 340-363; world 342's walk gets no labels and train leaves it out with a warning), then 3
# epochs (cosine from 2.5e-4) from step 2's weights on all the recordings.
$U dataset build --worlds 300-331 --frames 600 --bends --seed 300 --altitudes 50,60,70,60 --pitches 0,0,0,15 \
    --out runs/data/train-b
$U dataset build --worlds 340-363 --frames 600 --junctions --straight-on --seed 340 --altitudes 50,60,70,60 \
    --pitches 0,0,0,15 --out runs/data/train-s
$U train --data "${DATA[@]}" runs/data/train-b/*/labeled runs/data/train-s/*/labeled --model uavpatrolnet \
    --init runs/models2/uavpatrolnet-rot/best.pt --out runs/models5/upn-bends-straight --batch-size 32 \
    --val-fraction 0.15 --frame-step 2 --epochs 3 --lr 2.5e-4 --lr-schedule cosine --balance 0.5 \
    --max-rotation 12 --threads 2 --seed 2 --no-progress

# UAVPatrolNet step 4: 48 more walks round sharp bends (seeds 600-647;
# world 642's walk gets no labels), then 3 epochs (cosine from 1.5e-4) from step 3's weights on
# all the recordings; the lowest validation loss (epoch 2) is exported.
$U dataset build --worlds 600-647 --frames 600 --bends --seed 600 --altitudes 50,60,70,60 --pitches 0,0,0,15 \
    --out runs/data/bends18
$U train --data "${DATA[@]}" runs/data/train-b/*/labeled runs/data/train-s/*/labeled runs/data/bends18/*/labeled \
    --model uavpatrolnet --init runs/models5/upn-bends-straight/best.pt --out runs/models18/upn-bends48 \
    --batch-size 32 --val-fraction 0.15 --frame-step 2 --epochs 3 --lr 1.5e-4 --lr-schedule cosine --balance 0.5 \
    --max-rotation 12 --threads 2 --seed 18 --no-progress

# UAVPatrolNet step 5: 48 more walks round sharp bends (seeds 650-697;
# world 680's walk gets no labels) and 24 more junction walks that go straight on (seeds 700-723),
# then 3 epochs (cosine from 1e-4) from step 4's weights on all the recordings; the lowest
# validation loss (epoch 2) is exported.
$U dataset build --worlds 650-697 --frames 600 --bends --seed 650 --altitudes 50,60,70,60 --pitches 0,0,0,15 \
    --out runs/data/bends19
$U dataset build --worlds 700-723 --frames 600 --junctions --straight-on --seed 700 --altitudes 50,60,70,60 \
    --pitches 0,0,0,15 --out runs/data/straight19
$U train --data "${DATA[@]}" runs/data/train-b/*/labeled runs/data/train-s/*/labeled runs/data/bends18/*/labeled \
    runs/data/bends19/*/labeled runs/data/straight19/*/labeled --model uavpatrolnet \
    --init runs/models18/upn-bends48/best.pt --out runs/models20/upn-s5 --batch-size 32 --val-fraction 0.15 \
    --frame-step 2 --epochs 3 --lr 1e-4 --lr-schedule cosine --balance 0.5 --max-rotation 12 --threads 2 --seed 20 \
    --no-progress

# TrailNet diverged at lr 1e-3 after epoch 2; its best (epoch 2) is fine-tuned at 3e-4.
$U train --data runs/data/train/*/labeled --model trailnet --out runs/models/trailnet \
    --epochs 2 --lr 1e-3 --frame-step 3 --threads 1 --seed 0 "${COMMON[@]}"
$U train --data runs/data/train/*/labeled --model trailnet --init runs/models/trailnet --out runs/models/trailnet-ft \
    --epochs 5 --lr 3e-4 --frame-step 3 --threads 1 --seed 1 "${COMMON[@]}"

$U export --model runs/models20/upn-s5 --out src/uavpatrol/assets/uavpatrolnet.onnx
$U export --model runs/models2/dronet-rot --out src/uavpatrol/assets/dronet.onnx
$U export --model runs/models/trailnet-ft --out src/uavpatrol/assets/trailnet.onnx
# the weights for `train --init`, without the optimizer's state (a third of the size)
.venv/bin/python -c "from uavpatrol.models.checkpoint import read_checkpoint, save_checkpoint; \
c = read_checkpoint('runs/models20/upn-s5/best.pt'); c.pop('optimizer_state', None); \
save_checkpoint('src/uavpatrol/assets/uavpatrolnet.pt', c)"
$U evaluate --data runs/data/test/*/labeled --models runs/models20/upn-s5 runs/models2/dronet-rot \
    runs/models/trailnet-ft --out runs/eval --overlays 4
