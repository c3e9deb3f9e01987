#!/usr/bin/env bash
# The whole training recipe of a model on one grasp dataset, resumable: rerun the same command
# to go on (finished stages are skipped, a stopped one resumes from its last checkpoint).
#
#   bash examples/retrain.sh DATASET RUNS [THREADS]
#
# DATASET: a grasp dataset folder (e.g. one `regiongrasp assemble` wrote); RUNS: a folder for
# the stages' run folders. The weights to use are RUNS/tune/model.safetensors
# (`regiongrasp generate ... --weights RUNS/tune/model.safetensors`).
#
# Stages (model card): the O-Enc pretrained (Point-MAE) on 20 train-split meshes of each
# library family; the CVAE trained on DATASET with that O-Enc frozen, every sample turned with
# its object by one of 4 fixed random rotations per object, the KL weight ramped up over the
# first 2000 steps (without the ramp the posterior collapsed); then fine-tuned with the
# prior-sample terms (thumb on the region, no penetration, joints within limits, fingertips
# on the object). Environment: PER_FAMILY (pretraining meshes a family, 20), PRETRAIN_STEPS
# (default: pretrain.epochs of the config), STEPS1 / STEPS2 (the two training stages' steps).
set -euo pipefail

data=${1:?usage: retrain.sh DATASET RUNS [THREADS]}
runs=${2:?usage: retrain.sh DATASET RUNS [THREADS]}
threads=${3:-1}
steps1=${STEPS1:-6000}
steps2=${STEPS2:-1500}
per_family=${PER_FAMILY:-20}
pretrain_steps=()
if [ -n "${PRETRAIN_STEPS:-}" ]; then pretrain_steps=(--max-steps "$PRETRAIN_STEPS"); fi
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$runs"

# run_stage NAME FINAL_FILE COMMAND...: skip when FINAL_FILE exists, resume a started run.
run_stage() {
    local name=$1 final=$2
    shift 2
    if [ -f "$runs/$name/$final" ]; then
        echo "$name: done ($runs/$name/$final)"
        return
    fi
    if [ -e "$runs/$name/checkpoints/latest" ]; then
        # A resumed run keeps its own config: pass everything but the --set overrides.
        local kept=()
        while [ $# -gt 0 ]; do
            if [ "$1" = --set ]; then shift 2; else kept+=("$1"); shift; fi
        done
        echo "$name: resuming"
        "${kept[@]}" --out "$runs/$name" --resume
    else
        echo "$name: starting"
        "$@" --out "$runs/$name"
    fi
}

if [ ! -f "$runs/pretrain-objects/.done" ]; then
    python "$here/export_pretrain_objects.py" "$runs/pretrain-objects" "$per_family"
    touch "$runs/pretrain-objects/.done"
fi

run_stage pretrain o_enc.safetensors \
    regiongrasp pretrain --objects "$runs/pretrain-objects" --threads "$threads" --quiet "${pretrain_steps[@]}"

run_stage stage1 model.safetensors \
    regiongrasp train --dataset "$data" --threads "$threads" --quiet \
    --set train.o_enc_init="$runs/pretrain/o_enc.safetensors" --set train.epochs=100 --max-steps "$steps1" \
    --set train.val_every=1000 --set train.rotation=so3 --set train.rotation_bank=4 --set loss.kl_warmup_steps=2000

run_stage tune model.safetensors \
    regiongrasp train --dataset "$data" --threads "$threads" --quiet \
    --set train.init="$runs/stage1/model.safetensors" --set train.epochs=100 --max-steps "$steps2" \
    --set train.val_every=500 --set optim.lr=1e-4 --set optim.lr_h_enc=1e-4 --set optim.warmup_steps=100 \
    --set loss.prior_region=5 --set loss.prior_penetration=100 --set loss.penetration=60 \
    --set loss.prior_pose=0.02 --set loss.prior_contact=5 \
    --set train.rotation=so3 --set train.rotation_bank=4

echo "weights: $runs/tune/model.safetensors"
