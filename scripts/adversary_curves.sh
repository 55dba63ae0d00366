#!/usr/bin/env bash
# Short training curves with and without the adversary, on demonstrations the toolkit simulates: human glove and
# human video labels, DexH13 and gripper, grasp_single (scripted planner). Prints, per evaluation step, the MSE,
# the discriminator's accuracy and the held-out linear probe's balanced accuracy of `ours` and `no-adv`.
# CURVES_DIR (default out/curves), CURVES_STEPS (default 300), CURVES_EPISODES per embodiment (default 6).
set -euo pipefail
out=${CURVES_DIR:-out/curves}
steps=${CURVES_STEPS:-300}
n=${CURVES_EPISODES:-6}
mkdir -p "$out"
export MUJOCO_GL=${MUJOCO_GL:-egl}
demo() {  # NAME, then advdex-eval demos and jaas-map arguments
  local name=$1; shift
  [ -e "$out/$name.jaas.zarr" ] && return
  advdex-eval demos --task grasp_single -n "$n" --image-size 48 --out "$out/demos/$name" --overwrite --quiet "$@" \
    | jaas-map --from "$from" --out "$out/$name.jaas.zarr" --quiet --overwrite
}
from=mano demo glove --embodiment mano --labels glove
from=mano demo video --embodiment mano --labels video --seed 1
from=dexh13 demo dexh13 --embodiment dexh13
from=gripper demo gripper --embodiment gripper
for recipe in ours no-adv; do
  advdex-train --mix "$out/glove.jaas.zarr:5" --mix "$out/video.jaas.zarr:4" --mix "$out/gripper.jaas.zarr:1" \
    --mix "$out/dexh13.jaas.zarr:1" --recipe "$recipe" --steps "$steps" --batch 32 --set policy.image_size=48 \
    --set train.val_fraction=0.25 --set train.warmup=$((steps / 10)) --eval-every $((steps / 4)) --save-every "$steps" --log-every 10 --workers 0 \
    --out "$out/$recipe" --overwrite --quiet >/dev/null
done
python - "$out" <<'PY'
import json, sys
from pathlib import Path
out = Path(sys.argv[1])
print("| recipe | step | loss_mse | lambda | disc_acc | probe balanced acc (chance) | 95% over episodes (n) | val_loss_mse |")
print("|---|--:|--:|--:|--:|--:|--:|--:|")
for recipe in ("ours", "no-adv"):
    merged = {}
    for line in (out / recipe / "metrics.jsonl").read_text().splitlines():
        row = json.loads(line)
        merged.setdefault(row["step"], {}).update(row)
    fmt = lambda v: "-" if v is None else f"{v:.3f}"
    for step, row in sorted(merged.items()):
        if "probe_balanced_accuracy" not in row and step != min(merged):
            continue
        print(f"| {recipe} | {step} | {fmt(row.get('loss_mse'))} | {fmt(row.get('lambda'))} | "
              f"{fmt(row.get('disc_acc'))} | {fmt(row.get('probe_balanced_accuracy'))} "
              f"({fmt(row.get('probe_chance'))}) | {fmt(row.get('probe_ci_low'))}-{fmt(row.get('probe_ci_high'))} "
              f"({row.get('probe_n_heldout_episodes', '-')}) | {fmt(row.get('val_loss_mse'))} |")
PY
