#!/usr/bin/env bash
# Regenerates every number and figure of docs/6dof.md's "The paper's controllers on the
# 6-DOF vehicle" and the table of "Controllers that fly it on the fins" (about 7 minutes
# on this 2-core machine: ct_fins and LOS + PID take the Python loop).
#   bash docs/reproduce_6dof.sh [OUT]      (default OUT: runs/6dof)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/6dof}
mkdir -p "$out" docs/figures/6dof

run() {  # name, then auv-mj run arguments
  local name=$1; shift
  auv-mj run "$@" --set name="$name" --out "$out/$name" --force --quiet --no-record || true
}
run case1 case1
run case2 case2
run case1_6dof case1_6dof
run case1_6dof_direct case1_6dof --set six_dof.allocation=direct
run case2_6dof case2_6dof
run case2_6dof_direct case2_6dof --set six_dof.allocation=direct
run case2_6dof_direct_paper_drag case2_6dof --set six_dof.allocation=direct \
  --set hydrodynamics.Y_vv=-131.0 --set hydrodynamics.N_rr=-188.0  # the paper's cross-flow drag
run case1_6dof_limits case1_6dof --set actuators.tau_u_max=3.9 --set actuators.tau_r_max=2.0

auv-mj compare "$out/case1" "$out/case1_6dof_direct" "$out/case1_6dof" \
  --out "$out/compare_case1" --force --quiet --no-record
auv-mj compare "$out/case1_6dof_direct" "$out/case2_6dof_direct" \
  --out "$out/compare_ct_smc" --force --quiet --no-record || true
for fig in trajectory errors inputs six_dof; do
  cp "$out/compare_case1/compare_$fig.png" "docs/figures/6dof/case1_$fig.png"
done
cp "$out/case1_6dof_direct/figures/six_dof.png" docs/figures/6dof/case1_6dof_direct_vehicle.png
cp "$out/case1_6dof/figures/six_dof.png" docs/figures/6dof/case1_6dof_fins_vehicle.png

python - "$out" <<'PY'
import json, pathlib, sys
out = pathlib.Path(sys.argv[1])
for run in ("case1", "case2", "case1_6dof_direct", "case1_6dof", "case1_6dof_limits",
            "case2_6dof_direct", "case2_6dof_direct_paper_drag", "case2_6dof"):
    m = json.loads((out / run / "metrics.json").read_text())
    six = m.get("six_dof", {})
    print(f"{run:20s} {m['status']:8s} t={m['sim_time']:7.1f} eta_e1 mean {m['eta_e1']['mean']:8.3f} "
          f"max {m['eta_e1']['max']:8.3f}  |psi_e| {m['abs_psi_e']['mean']:.3f}  "
          f"max|tau| {m['max_abs_tau_u']:.1f} {m['max_abs_tau_r']:.1f}  "
          + " ".join(f"{k} {v:.3f}" for k, v in six.items()))
PY

# --- Flying it on the fins: controller x allocation x disturbance, trajectories 1 and 2 -------
# (docs/6dof.md, "Controllers that fly it on the fins"). Disturbances: eq. (40) as printed
# (the scenarios' default), eq. (40) scaled to the actuators (auv_mj.disturbance_scaling,
# its --set arguments; on trajectory 2 every controller gets Case 3's), none. Trajectory 2 is Case 3/4 from the pose [-1, 18, 0] (case3_y18,
# case4_y18) on the 6-DOF vehicle, RK4 at 10 ms like case1_6dof.
none=(--set disturbance.noise=false --set "disturbance.uncertainty=[0.0,0.0,0.0]"
      --set "disturbance.constant=[0.0,0.0,0.0]" --set "disturbance.amplitude=[0.0,0.0,0.0]")
six=(--set vehicle.model=remus100_6dof --set simulation.timestep=0.01
     --set simulation.integrator=rk4 --set simulation.log_interval=0.05)
thrust=(--set actuators.tau_u_max=3.9897388888888887)  # the propeller's k_thrust rpm_max^2
traj2=(--set trajectory=trajectory2 --set t_end=414.1592653589793
       --set "initial.pose=[-1.0,18.0,0.0]")
printed=(--set "disturbance.uncertainty=[0.1,0.2,0.15]" --set "disturbance.constant=[-3.0,5.0,2.0]"
         --set "disturbance.amplitude=[2.0,0.2,1.0]" --set "disturbance.noise_gain=[2.0,5.0,3.0]")
read -r -a scaled1 <<< "$(python -m auv_mj.disturbance_scaling case1_6dof)"
read -r -a scaled3 <<< "$(python -m auv_mj.disturbance_scaling case3_y18 --set vehicle.model=remus100_6dof)"
for d in printed scaled none; do
  case $d in
    printed) d1=(); d3=(); dl1=("${printed[@]}"); dl2=("${printed[@]}") ;;
    scaled) d1=("${scaled1[@]}"); d3=("${scaled3[@]}"); dl1=(); dl2=("${scaled3[@]}") ;;
    none) d1=("${none[@]}"); d3=("${none[@]}"); dl1=("${none[@]}"); dl2=("${none[@]}") ;;
  esac
  run "t1_ct_fins_$d" case1_6dof "${d1[@]}"
  run "t1_ctfins_fins_$d" case1_6dof --set controller.kind=ct_fins "${thrust[@]}" "${d1[@]}"
  run "t1_smc_fins_$d" case2_6dof "${d1[@]}"
  run "t1_lospid_fins_$d" examples/los_pid_6dof.toml "${dl1[@]}"
  run "t1_ct_direct_$d" case1_6dof --set six_dof.allocation=direct "${d1[@]}"
  run "t2_ct_fins_$d" case3_y18 "${six[@]}" "${d3[@]}"
  run "t2_ctfins_fins_$d" case3_y18 "${six[@]}" --set controller.kind=ct_fins "${thrust[@]}" "${d3[@]}"
  run "t2_smc_fins_$d" case4_y18 "${six[@]}" "${d3[@]}"
  run "t2_lospid_fins_$d" examples/los_pid_6dof.toml "${traj2[@]}" "${dl2[@]}"
  run "t2_ct_direct_$d" case3_y18 "${six[@]}" --set six_dof.allocation=direct "${d3[@]}"
done
python docs/fins_table.py "$out"
