#!/bin/sh
# The comprehensive four-bar analysis: linear / outer / inline, embedded (cold and warm cache) and
# through a section-service process (cold and warm service cache). Prints one table row per run
# (bench/comprehensive.md). Usage, from the workspace root after
#   cargo build --release -p dynamics-engine --bin dynamics-engine -p section-service --bin section-service:
#   sh bench/comprehensive.sh            # all rows
#   MODES="outer" SERVICE=0 sh bench/comprehensive.sh
set -eu
BIN=${BIN:-target/release/dynamics-engine}
SS=${SS:-target/release/section-service}
OUT=${OUT:-/tmp/vamflex-bench-comprehensive}
MODES=${MODES:-"linear outer inline"}
SERVICE=${SERVICE:-1}
PORT=${PORT:-8731}
rm -rf "$OUT"; mkdir -p "$OUT"
for mode in $MODES; do
  python3 - "$mode" "$OUT/scene-$mode.json" <<'PY'
import json, sys
d = json.load(open("scenes/four-bar-comprehensive.json"))
d["coupling"]["mode"] = sys.argv[1]
json.dump(d, open(sys.argv[2], "w"))
PY
done
run() { # label mode extra-args...
  label=$1; mode=$2; shift 2
  "$BIN" run "$OUT/scene-$mode.json" --out "$OUT/$label" --no-figures "$@" > "$OUT/$label.log" 2>&1 || {
    echo "run $label failed:"; cat "$OUT/$label.log"; exit 1; }
}
for mode in $MODES; do
  run "$mode-embedded-cold" "$mode" --cache-dir "$OUT/cache-$mode"
  run "$mode-embedded-warm" "$mode" --cache-dir "$OUT/cache-$mode"
done
if [ "$SERVICE" = 1 ]; then
  for mode in $MODES; do
    "$SS" serve --addr "127.0.0.1:$PORT" --cache-dir "$OUT/svc-cache-$mode" > "$OUT/svc-$mode.log" 2>&1 &
    pid=$!
    i=0; until curl -sf "http://127.0.0.1:$PORT/healthz" > /dev/null 2>&1; do
      i=$((i+1)); [ $i -gt 100 ] && { echo "service did not start"; kill $pid; exit 1; }; sleep 0.1; done
    run "$mode-service-cold" "$mode" --service "http://127.0.0.1:$PORT"
    run "$mode-service-warm" "$mode" --service "http://127.0.0.1:$PORT"
    kill $pid; wait $pid 2>/dev/null || true
  done
fi
python3 - "$OUT" <<'PY'
import json, os, sys
out = sys.argv[1]
rows = sorted(d for d in os.listdir(out) if os.path.isdir(os.path.join(out, d)) and not d.startswith(("cache", "svc")))
ref = None
for r in rows:
    if r.startswith("outer-embedded-cold"):
        ref = json.load(open(os.path.join(out, r, "summary.json")))
print("| run | wall s | passes | per-pass change | steps (last pass) | Newton its (all passes) | analyses | cache hits | states queried | requests | peak z_C mm | Δ peak z_C vs outer | Δ peak root1_F1 vs outer |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for r in rows:
    s = json.load(open(os.path.join(out, r, "summary.json")))
    c = s.get("coupling", {})
    ch = [p["change"] for p in c.get("passes", []) if p.get("change") is not None]
    nits = sum(p["newton_iterations"] for p in c.get("passes", []))
    peak = lambda d, k: max(abs(d["sensors"][k]["min"]), abs(d["sensors"][k]["max"]))
    dz = df = ""
    if ref is not None:
        dz = "%.1e" % ((peak(s, "z_C") - peak(ref, "z_C")) / peak(ref, "z_C"))
        df = "%.1e" % ((peak(s, "root1_F1") - peak(ref, "root1_F1")) / peak(ref, "root1_F1"))
    print("| %s | %.2f | %d | %s | %d | %d | %d | %d | %d | %d | %.4f | %s | %s |" % (
        r, s["wall_time_s"], s["passes"], ", ".join("%.1e" % x for x in ch) or "–", s["steps"], nits,
        c.get("analyses", 0), c.get("cache_hits", 0), c.get("states_queried", 0), c.get("requests", 0),
        1e3 * peak(s, "z_C"), dz, df))
PY
