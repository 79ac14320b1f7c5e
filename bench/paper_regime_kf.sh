#!/usr/bin/env bash
# Does the `balanced` preset's fluid-stiffness scaling (Kf x 0.1) hold at the paper's slow
# injection? docs/accuracy.md, "The paper's slow regime". The 4 mm sample at Sh = 0.55 with
# k0 = 1e-18 m^2 and Q = 5e-7 m^3/s (the paper's rate; about 0.1 s of injection to breakdown),
# seeds 1-5, with `balanced` and with `balanced` at the true Kf (which needs density scaling to
# the median grain, numerics.density_scaling_quantile = 0.5), plus `accurate` for seeds 1-2
# and `balanced` with only the quantile at 0.5 for seeds 1 and 3 (to tell the two apart).
# Two runs at a time; a run already finished in the folder is skipped, an interrupted one
# continues from its checkpoint. About 4.5 h of CPU on the 2-core machine (a balanced run
# 3-5 min, one at the true Kf 20-30 min, an accurate one 30-45 min). Writes
# docs/bench/paper_regime_kf.json (or $2) and prints the table.
# Environment: KINDS (default "bal kf1 acc q05") picks the kinds of run, JOBS (default 2) how many
# run at a time, HBSFRAC a binary to use instead of building target/release/hbsfrac (a copy
# keeps a long run apart from rebuilds), SH the hydrate saturation (default 0.55).
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-out/paper_regime_kf}"
out="${2:-docs/bench/paper_regime_kf.json}"
kinds="${KINDS:-bal kf1 acc q05}"
if [ -z "${HBSFRAC:-}" ]; then
  cargo build --release --quiet
  HBSFRAC=target/release/hbsfrac
fi
export HBSFRAC
export SH="${SH:-0.55}"
mkdir -p "$runs"
jobs=""
for s in 1 2 3 4 5; do
  for k in bal kf1; do case " $kinds " in *" $k "*) jobs="$jobs $k:$s" ;; esac; done
done
case " $kinds " in *" acc "*) jobs="$jobs acc:1 acc:2" ;; esac
case " $kinds " in *" q05 "*) jobs="$jobs q05:1 q05:3" ;; esac
one() {
  kind=${1%%:*}
  s=${1##*:}
  d="$2/s${s}_$kind"
  [ -f "$d/summary.json" ] && return 0
  case $kind in
    bal) extra=() ;;
    kf1) extra=(--set fluid.kf_scale=1 --set numerics.density_scaling_quantile=0.5) ;;
    acc) extra=(--preset accurate) ;;
    q05) extra=(--set numerics.density_scaling_quantile=0.5) ;;
  esac
  if [ -f "$d/checkpoint.bin" ]; then
    "$HBSFRAC" resume "$d/checkpoint.bin" --quiet
  else
    "$HBSFRAC" run --width 4e-3 --height 4e-3 --sh "$SH" --seed "$s" \
      --set fluid.k0=1e-18 --t-max 0.3 --threads 1 --quiet --checkpoint-every 0.01 \
      "${extra[@]}" --out "$d"
  fi
}
export -f one
printf '%s\n' $jobs | xargs -P "${JOBS:-2}" -I{} bash -c 'one "$@"' _ {} "$runs"
python3 - "$runs" "$out" <<'EOF'
import json, sys, statistics as st, pathlib
sys.path.insert(0, "bench")
from curves import curve, at, rel_l2
runs, out = pathlib.Path(sys.argv[1]), sys.argv[2]
rows = {}
for d in sorted(runs.glob("s*_*")):
    f = d / "summary.json"
    if not f.is_file():
        continue
    s = json.loads(f.read_text())
    seed, kind = d.name[1:].split("_")
    rows.setdefault(kind, {})[int(seed)] = {
        "breakdown": s["breakdown"],
        "breakdown_pressure_pa": s["breakdown_pressure_pa"],
        "breakdown_time_s": s["breakdown_time_s"],
        "cracks_total": s["cracks"]["total"],
        "cracks_shear": s["cracks"]["shear"],
        "steps": s["steps"],
        "wall_time_s": s["wall_time_s"],
    }
def run_l2(seed):
    # one seed's balanced curve against its true-Kf curve, on 200 points up to the true-Kf
    # run's breakdown time
    ref, tb = curve(runs / f"s{seed}_kf1"), rows["kf1"][seed]["breakdown_time_s"]
    b = curve(runs / f"s{seed}_bal")
    xs = [tb * k / 199 for k in range(200)]
    return rel_l2([at(b, x) for x in xs], [at(ref, x) for x in xs])
def ensemble_l2(seeds):
    # the accuracy benchmark's curve error (src/bench/accuracy.rs): the ensemble-mean curves
    # on 200 points up to the reference ensemble's mean breakdown time
    t_ref = st.mean(rows["kf1"][s]["breakdown_time_s"] for s in seeds)
    xs = [t_ref * k / 199 for k in range(200)]
    mean = lambda kind: [st.mean(at(curve(runs / f"s{s}_{kind}"), x) for s in seeds) for x in xs]
    return rel_l2(mean("bal"), mean("kf1"))
def stats(kind, key):
    v = [r[key] for r in rows.get(kind, {}).values() if r[key] is not None]
    return (st.mean(v), st.stdev(v) if len(v) > 1 else 0.0, len(v)) if v else None
report = {"runs": rows, "means": {}}
print("| seed | balanced Pb (MPa) | t_b (s) | cracks | true Kf Pb (MPa) | t_b (s) | cracks | Pb ratio | t_b ratio | curve L2 |")
print("|---|---|---|---|---|---|---|---|---|---|")
for seed in sorted(rows.get("bal", {})):
    b, k = rows["bal"][seed], rows.get("kf1", {}).get(seed)
    cells = [str(seed), "%.3f" % (b["breakdown_pressure_pa"] / 1e6), "%.4f" % b["breakdown_time_s"], str(b["cracks_total"])]
    if k:
        b["curve_l2_against_true_kf"] = run_l2(seed)
        cells += ["%.3f" % (k["breakdown_pressure_pa"] / 1e6), "%.4f" % k["breakdown_time_s"], str(k["cracks_total"]),
                  "%.3f" % (b["breakdown_pressure_pa"] / k["breakdown_pressure_pa"]),
                  "%.3f" % (b["breakdown_time_s"] / k["breakdown_time_s"]), "%.3f" % b["curve_l2_against_true_kf"]]
    else:
        cells += ["-"] * 6
    print("| " + " | ".join(cells) + " |")
for kind in rows:
    report["means"][kind] = {key: stats(kind, key) for key in
                             ("breakdown_pressure_pa", "breakdown_time_s", "cracks_total", "wall_time_s")}
    m = report["means"][kind]
    print(kind, "mean Pb %.3f MPa (std %.3f, n %d)" % (m["breakdown_pressure_pa"][0] / 1e6, m["breakdown_pressure_pa"][1] / 1e6, m["breakdown_pressure_pa"][2]),
          "t_b %.4f s" % m["breakdown_time_s"][0], "cracks %.1f" % m["cracks_total"][0], "wall %.0f s" % m["wall_time_s"][0])
pairs = [s for s in rows.get("bal", {}) if s in rows.get("kf1", {})]
if pairs:
    r = [rows["bal"][s]["breakdown_pressure_pa"] / rows["kf1"][s]["breakdown_pressure_pa"] for s in pairs]
    q = [rows["bal"][s]["breakdown_time_s"] / rows["kf1"][s]["breakdown_time_s"] for s in pairs]
    l2 = [rows["bal"][s]["curve_l2_against_true_kf"] for s in pairs]
    report["paired"] = {"seeds": pairs, "pb_ratio_mean": st.mean(r), "pb_ratio_std": st.stdev(r) if len(r) > 1 else 0.0,
                        "tb_ratio_mean": st.mean(q), "curve_l2_mean": st.mean(l2),
                        "ensemble_curve_error": ensemble_l2(pairs)}
    print("paired over seeds %s: balanced/true-Kf Pb %.3f (std %.3f), t_b %.3f, per-run curve L2 %.3f;"
          " ensemble curve error %.3f" % (pairs, st.mean(r), report["paired"]["pb_ratio_std"], st.mean(q),
                                          st.mean(l2), report["paired"]["ensemble_curve_error"]))
pathlib.Path(out).write_text(json.dumps(report, indent=1) + "\n")
print("wrote", out)
EOF
