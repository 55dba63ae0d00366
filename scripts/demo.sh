#!/usr/bin/env bash
# The demo: toy data the toolkit makes itself -> JAAS stores -> inspection, through the installed commands.
set -euo pipefail
out=${DEMO_DIR:-out/demo}
rm -rf "$out" && mkdir -p "$out"

echo "== 1. example MANO episodes (synthetic), converted to a JAAS store" >&2
jaas-map example mano --out "$out/mano" -n 3 | jaas-map --from mano --domain human_glove --out "$out/mano.jaas.zarr" --quiet

echo "== 2. the same for a DexH13 hand and a parallel gripper" >&2
jaas-map example dexh13 --out "$out/dexh13" -n 2 | jaas-map --from dexh13 --out "$out/dexh13.jaas.zarr" --quiet
jaas-map example gripper --out "$out/gripper" -n 2 | jaas-map --from gripper --out "$out/gripper.jaas.zarr" --quiet

echo "== 3. one mixed store, validated and inspected" >&2
jaas-map merge "$out/mano.jaas.zarr" "$out/dexh13.jaas.zarr" "$out/gripper.jaas.zarr" --out "$out/mixed.jaas.zarr" \
  --drop-partial | jaas-map validate | jaas-map inspect
