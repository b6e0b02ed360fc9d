#!/usr/bin/env bash
# Benchmark of sweeps beyond one process (docs/scale-out.md): a 64-run four-bar sweep (the headline scene's
# meshed bars with linear coupling, 8 crank speeds x 8 defect angles) run
#   1. in-process, --jobs 1 and --jobs 2;
#   2. against one local service, --jobs 2;
#   3. as a Slurm job array (%2) against that service (needs a running Slurm: deploy/slurm/local-cluster.sh);
#   4. through nginx (deploy/nginx/vamflex-sections.conf) and 3 replicas, --jobs 2;
# and one run alone (the direct cost of a run). Prints a Markdown table; each sweep starts from an empty
# output folder, the services from empty caches.
#
# Usage: bench/scale-out.sh BIN_DIR   (release binaries: section-service, dynamics-engine)
# Needs: python3, nginx, curl; Slurm optional (skipped when sinfo does not answer).
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=$(cd "${1:?usage: scale-out.sh BIN_DIR}" && pwd)
ROOT=$PWD
W=$(mktemp -d)
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
  [ -f "$W/nginx/nginx.pid" ] && kill "$(cat "$W/nginx/nginx.pid")" 2>/dev/null || true
  rm -rf "$W"
}
trap cleanup EXIT
export RAYON_NUM_THREADS=1

python3 - "$ROOT" "$W" <<'PY'
import json, sys
root, w = sys.argv[1], sys.argv[2]
s = json.load(open(f"{root}/scenes/four-bar-comprehensive.json"))
s["coupling"] = {"mode": "linear"}
s.pop("recovery", None)
json.dump(s, open(f"{w}/base.json", "w"))
sweep = {
    "scene": "base.json",
    "parameters": [
        {"name": "omega", "range": {"start": 8, "stop": 15, "count": 8}, "set": [
            {"pointer": "/joints/0/phi/rate"},
            {"pointer": "/initial_conditions/bodies/0/angular_velocity/2"},
            {"pointer": "/initial_conditions/bodies/1/velocity/0", "scale": -0.12},
            {"pointer": "/initial_conditions/bodies/2/angular_velocity/2"}]},
        {"name": "defect_deg", "range": {"start": 3, "stop": 5, "count": 8}, "set": [
            {"pointer": "/joints/2/axis/0", "map": "sin_deg"},
            {"pointer": "/joints/2/axis/2", "map": "cos_deg"}]},
    ],
    "combine": "product",
    "metrics": ["z_C.peak", "steps"],
}
json.dump(sweep, open(f"{w}/sweep.json", "w"))
PY

now() { date +%s.%N; }
row() { printf '| %s | %s | %.1f | %.2f |\n' "$1" "$2" "$3" "$(python3 -c "print($3/64)")"; }
start_service() { # port cache-dir
  "$BIN/section-service" serve --addr "127.0.0.1:$1" --cache-dir "$2" --workers 1 2>>"$W/services.log" &
  PIDS+=($!)
  until curl -sf "http://127.0.0.1:$1/healthz" >/dev/null; do sleep 0.05; done
}
metric() { curl -s "http://127.0.0.1:$1/metrics" | awk -v m="$2" '$1 == m { print $2 }'; }

echo "| how | workers | wall s (64 runs) | s per run |"
echo "|---|---:|---:|---:|"
"$BIN/dynamics-engine" sweep "$W/sweep.json" --check >&2
t=$(now); "$BIN/dynamics-engine" run "$W/base.json" --out "$W/one" --no-figures --cache-dir "$W/c0" >/dev/null 2>&1
t1=$(now); "$BIN/dynamics-engine" run "$W/base.json" --out "$W/one2" --no-figures --cache-dir "$W/c0" >/dev/null 2>&1
t2=$(now)
printf '| one run alone, in-process (cold cache, then warm) | 1 | %.2f, %.2f | |\n' "$(python3 -c "print($t1-$t)")" "$(python3 -c "print($t2-$t1)")"

for j in 1 2; do
  t=$(now); "$BIN/dynamics-engine" sweep "$W/sweep.json" --out "$W/local$j" --jobs $j --no-figures --cache-dir "$W/c$j" 2>/dev/null
  row "in-process (\`--jobs $j\`)" $j "$(python3 -c "print($(now)-$t)")"
done

start_service 18801 "$W/svc"
t=$(now); "$BIN/dynamics-engine" sweep "$W/sweep.json" --out "$W/svc2" --jobs 2 --no-figures --service http://127.0.0.1:18801 2>/dev/null
row "one service (\`--jobs 2 --service\`)" 2 "$(python3 -c "print($(now)-$t)")"
echo "one service: analyses $(metric 18801 vamflex_section_analyses_total), section cache hits $(metric 18801 vamflex_section_cache_hits_total), misses $(metric 18801 vamflex_section_cache_misses_total)" >&2

if command -v sinfo >/dev/null && sinfo -h >/dev/null 2>&1; then
  "$BIN/dynamics-engine" sweep "$W/sweep.json" --out "$W/slurm" --emit slurm --max-parallel 2 --no-figures \
    --service http://127.0.0.1:18801 >/dev/null
  t=$(now); sh "$W/slurm/submit.sh" >/dev/null
  until [ -f "$W/slurm/sweep.csv" ] && [ -z "$(squeue -h)" ]; do sleep 0.2; done
  row "Slurm array \`%2\`, one service (warm), until collect ends" 2 "$(python3 -c "print($(now)-$t)")"
  cmp <(cut -d, -f1-6 "$W/svc2/sweep.csv") <(cut -d, -f1-6 "$W/slurm/sweep.csv") >&2 && echo "slurm table = service table" >&2
fi

for k in 1 2 3; do start_service $((18810 + k)) "$W/rep$k"; done
mkdir -p "$W/nginx/logs"
sed -e 's/^\(\s*\)server 127\.0\.0\.1:872\([1-3]\)/\1server 127.0.0.1:1881\2/' -e 's/listen 127.0.0.1:8720;/listen 127.0.0.1:18810;/' \
  deploy/nginx/vamflex-sections.conf > "$W/nginx/v.conf"
cat > "$W/nginx/nginx.conf" <<NGX
pid $W/nginx/nginx.pid; error_log $W/nginx/logs/error.log; worker_processes 1;
events { worker_connections 512; }
http { access_log off; client_body_temp_path $W/nginx/b; proxy_temp_path $W/nginx/p; fastcgi_temp_path $W/nginx/f;
       uwsgi_temp_path $W/nginx/u; scgi_temp_path $W/nginx/s; include $W/nginx/v.conf; }
NGX
nginx -p "$W/nginx" -c "$W/nginx/nginx.conf"
t=$(now); "$BIN/dynamics-engine" sweep "$W/sweep.json" --out "$W/nginx-out" --jobs 2 --no-figures --service http://127.0.0.1:18810 2>/dev/null
row "nginx + 3 replicas (\`--jobs 2\`)" 2 "$(python3 -c "print($(now)-$t)")"
echo "replicas: analyses $(for k in 1 2 3; do metric $((18810 + k)) vamflex_section_analyses_total; done | tr '\n' ' ')" >&2
cmp <(cut -d, -f1-6 "$W/svc2/sweep.csv") <(cut -d, -f1-6 "$W/nginx-out/sweep.csv") >&2 && echo "nginx table = service table" >&2
cmp <(cut -d, -f1-6 "$W/local1/sweep.csv") <(cut -d, -f1-6 "$W/svc2/sweep.csv") >&2 && echo "service table = in-process table" >&2
