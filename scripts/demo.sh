#!/usr/bin/env bash
# The demo: the whole chain on data the toolkit makes itself, through the installed commands (README):
# simulated demonstrations (human glove, DexH13, gripper) -> JAAS stores -> one mixed store -> a short training
# run of the domain-adversarial policy -> its open-loop predictions scored by hand-metrics -> closed-loop trials
# of the checkpoint and of the scripted planner in MuJoCo. A few minutes on a 2-core CPU; DEMO_DIR sets the
# output directory (default out/demo), DEMO_STEPS the training steps (default 40).
set -euo pipefail
out=${DEMO_DIR:-out/demo}
steps=${DEMO_STEPS:-40}
rm -rf "$out" && mkdir -p "$out"
export MUJOCO_GL=${MUJOCO_GL:-egl}

echo "== 1. simulated demonstrations (scripted planner), converted to JAAS stores" >&2
advdex-eval demos --embodiment mano --task grasp_single -n 3 --image-size 48 --out "$out/demos/human" --quiet \
  | jaas-map --from mano --out "$out/human.jaas.zarr" --quiet
advdex-eval demos --embodiment dexh13 --task grasp_single -n 2 --image-size 48 --out "$out/demos/dexh13" --quiet \
  | jaas-map --from dexh13 --out "$out/dexh13.jaas.zarr" --quiet
advdex-eval demos --embodiment gripper --task grasp_single -n 2 --image-size 48 --out "$out/demos/gripper" --quiet \
  | jaas-map --from gripper --out "$out/gripper.jaas.zarr" --quiet

echo "== 2. one mixed store, validated and inspected" >&2
jaas-map merge "$out/human.jaas.zarr" "$out/dexh13.jaas.zarr" "$out/gripper.jaas.zarr" --out "$out/mixed.jaas.zarr" \
  --drop-partial | jaas-map validate | jaas-map inspect

echo "== 3. a short training run of the policy (GRL adversary on), $steps steps" >&2
ckpt=$(advdex-train "$out/mixed.jaas.zarr" --steps "$steps" --batch 16 --set policy.image_size=48 --workers 0 \
  --eval-every "$steps" --save-every "$steps" --out "$out/ckpt" --quiet)
echo "$ckpt" >&2

echo "== 4. its action chunks over the human store, scored by hand-metrics (mm)" >&2
advdex-eval predict --ckpt "$ckpt" "$out/human.jaas.zarr" --every 5 --out "$out/human.pred.zarr" --quiet \
  | hand-metrics --json | tee "$out/metrics.json"

echo "== 5. closed-loop trials in MuJoCo: the checkpoint, then the scripted planner (DexH13)" >&2
advdex-eval trials --policy "$ckpt" --tasks grasp_single --trials 2 --image-size 48 --out "$out/trials-ckpt"
advdex-eval trials --policy scripted --tasks grasp_single,push_cube --trials 2 --out "$out/trials-scripted"
