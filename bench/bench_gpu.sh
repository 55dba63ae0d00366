#!/usr/bin/env bash
# The GPU check of advdex-train, in under 8 minutes on one GPU: the in-process training-step figures on CUDA (bf16
# autocast, the default precision there), the real loop's samples/s at batch 64 and 256 (pinned memory, loader
# workers), and one short training of the default recipe whose checkpoint then predicts on the CPU.
#   bash bench/bench_gpu.sh            # with the project's environment (.venv, after make sync)
#   PYTHON=python3 bash bench/bench_gpu.sh   # an interpreter whose torch has CUDA and the project's packages
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-.venv/bin/python}
BIN=$(dirname "$(command -v "$PY")")
OUT=${BENCH_OUT:-bench/out/gpu}
mkdir -p "$OUT"
"$PY" -c 'import torch, sys; sys.exit(0 if torch.cuda.is_available() else "bench_gpu.sh: no CUDA device")'
timeout 180 "$PY" bench/bench_train.py --device cuda | tee "$OUT/train_step.jsonl"
"$PY" - "$OUT/bench48.zarr" <<'PYEOF'
import sys
sys.path.insert(0, "bench")
from bench_train import synthetic_store
synthetic_store(sys.argv[1], size=48)
PYEOF
for batch in 64 256; do
  timeout 150 "$BIN/advdex-train" "$OUT/bench48.zarr" --device cuda --steps 300 --batch "$batch" --log-every 50 \
    --eval-every 300 --set policy.image_size=48 --out "$OUT/ckpt-b$batch" --overwrite --quiet >/dev/null
  "$PY" - "$OUT/ckpt-b$batch/metrics.jsonl" "$batch" <<'PYEOF'
import json, statistics, sys
lines = [json.loads(line) for line in open(sys.argv[1])]
rate = statistics.median(line["samples_per_s"] for line in lines[2:])
print(json.dumps({"bench": "gpu_loop", "batch": int(sys.argv[2]), "samples_per_s": rate,
                  "data_wait_s": statistics.median(line["data_wait_s"] for line in lines[2:]),
                  "val_loss_mse": lines[-1].get("val_loss_mse")}))
PYEOF
done | tee "$OUT/loop.jsonl"
"$BIN/advdex-eval" predict --ckpt "$OUT/ckpt-b256" "$OUT/bench48.zarr" --every 10 --out "$OUT/pred.zarr" \
  --overwrite --quiet | "$BIN/hand-metrics" --json --bootstrap 0 --quiet > "$OUT/metrics.json"
echo "bench_gpu.sh: done; figures in $OUT"
