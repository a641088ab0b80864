#!/usr/bin/env bash
# Regenerates every number and figure quoted in docs/reproduction.md (about 2 minutes).
#   bash docs/reproduce.sh [OUT]      (default OUT: runs/reproduction)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/reproduction}
mkdir -p "$out" docs/figures

auv-mj compare case1 case2 --out "$out/cases12" --force --quiet
auv-mj compare case3 case4 --out "$out/cases34" --force --quiet
auv-mj compare case3_y18 case4_y18 --out "$out/cases34_y18" --force --quiet
auv-mj compare case1 case2 --set disturbance.noise=false --out "$out/cases12_nonoise" --force --quiet

for pair in cases12 cases34 cases34_y18 cases12_nonoise; do
  for fig in trajectory errors inputs disturbance; do
    src="$out/$pair/compare_$fig.png"
    [ -f "$src" ] && cp "$src" "docs/figures/${pair}_$fig.png"
  done
done
python - "$out" <<'PY'
import json, sys, pathlib
out = pathlib.Path(sys.argv[1])
for pair in ("cases12", "cases34", "cases34_y18", "cases12_nonoise"):
    for run in sorted((out / pair).iterdir()):
        m = out / pair / run.name / "metrics.json"
        if m.is_file():
            v = json.loads(m.read_text())
            print(pair, run.name, json.dumps({k: v[k] for k in (
                "eta_e1", "eta_e2", "abs_psi_e", "eta_e2_settling_time", "eta_e1_settling_time",
                "max_abs_tau_u", "max_abs_tau_r", "time_above_limit_u", "time_above_limit_r",
                "total_variation_per_s_u", "total_variation_per_s_r")} | (
                {"do_rms_error": v["do_rms_error"]} if "do_rms_error" in v else {})))
PY
