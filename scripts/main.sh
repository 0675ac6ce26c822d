#!/usr/bin/env bash
# The main job: install, then run the showcase scenarios (plots, summary.json, HTML report each)
# and print a summary table.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export MPLBACKEND=Agg NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1
scenarios="bevameter_loose_sand bevameter_muskeg bevameter_snow rig_rigid_onafeko rig_rigid_drawbar
           rig_rigid_multipass flat_track_mf_slip flat_track_mf_chirp vehicle_mf_step_steer
           validate_ding2011_smooth rig_hsstm_multipass rig_hsstm_pressure"
for sc in $scenarios; do
  hsstm run "$sc" --out "runs/$sc"
  hsstm report "runs/$sc" >/dev/null
done
# simulated against measured: cross-plots with slope, intercept, R^2 and RMSD in the run folder
hsstm crossplot runs/validate_ding2011_smooth data/reference/ding2011_smooth_wheel/measured.csv
python3 - <<'PY'
import json, pathlib
print("\n%-24s %-8s %8s %8s %8s  %s" % ("scenario", "status", "sim [s]", "rtf", "rtf_step",
                                        "headline"))
keys = ("max_pressure_pa", "final_plastic_sinkage_m", "drawbar_pull_coefficient", "sinkage_m",
        "relaxation_length_m", "motion_resistance_n_pass1", "yaw_rate_gain_1_per_s",
        "understeer_gradient_deg_per_g")
for d in sorted(pathlib.Path("runs").iterdir()):
    s = json.loads((d / "summary.json").read_text())
    m = s["metrics"]
    head = ", ".join(f"{k}={m[k]:.4g}" for k in keys if k in m)
    if not head:   # series: the first cases' drawbar pull coefficient and sinkage
        picks = [k for k in m if k.endswith((".drawbar_pull_coefficient", ".sinkage_m"))][:2]
        head = ", ".join(f"{k}={m[k]:.4g}" for k in picks or list(m)[:2])
    step = s.get("rtf_stepping")
    print("%-24s %-8s %8.1f %8.2f %8s  %s" % (d.name, s["status"], s["sim_time_s"], s["rtf"],
                                             "-" if step is None else f"{step:.2f}", head))
print("\nplots, timeseries.npz, summary.json and report.html are in runs/<scenario>/")
PY
