#!/usr/bin/env bash
# Benchmark of the section service over loopback: cached GET /v1/sections/{id} and cached
# /stiffness batches at 1, 8 and 64 connections with wrk (fixed duration per run, so bounded), then one
# 100 000-state trapeze batch end to end with the server's own JSON/compute split (Server-Timing header).
#
# Usage: bench/section-service-http.sh [BIN] [SECONDS]   (BIN defaults to target/release/section-service)
# Needs: wrk, curl, python3. Writes bench/section-service-http.md.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-target/release/section-service}
DUR=${2:-5}
OUT=bench/section-service-http.md
WORK=$(mktemp -d)
PORT=${PORT:-18720}
BASE=http://127.0.0.1:$PORT
trap 'kill $SERVER 2>/dev/null || true; rm -rf "$WORK"' EXIT

"$BIN" mesh rectangle --width 0.1 --height 0.1 --nx 10 --ny 10 --kind quad8 --E 7.3e10 --nu 0.33 --rho 2800 \
  --out "$WORK/mesh.json"
python3 - "$WORK" <<'PY'
import json, random, sys
w = sys.argv[1]
mesh = json.load(open(f"{w}/mesh.json"))
json.dump({"mesh": mesh}, open(f"{w}/section.json", "w"))
random.seed(1)
def state(s):
    return [s * random.uniform(-1e-3, 1e-3), s * random.uniform(-1e-4, 1e-4), s * random.uniform(-1e-4, 1e-4),
            s * random.uniform(-0.1, 0.1), s * random.uniform(-0.1, 0.1), s * random.uniform(-0.1, 0.1)]
small = [state(1) for _ in range(16)]
json.dump({"model": "trapeze", "strains": small}, open(f"{w}/stiff16.json", "w"))
json.dump({"model": "exact", "strains": small[:4], "outputs": ["forces", "tangent"]}, open(f"{w}/exact4.json", "w"))
big = [state(1) for _ in range(100_000)]
json.dump({"model": "trapeze", "strains": big, "outputs": ["forces"]}, open(f"{w}/big_forces.json", "w"))
json.dump({"model": "trapeze", "strains": big}, open(f"{w}/big_all.json", "w"))
PY

"$BIN" serve --addr 127.0.0.1:$PORT --cache-dir "$WORK/cache" --workers 2 2>"$WORK/server.log" &
SERVER=$!
for _ in $(seq 100); do curl -sf $BASE/healthz >/dev/null && break; sleep 0.1; done
ID=$(curl -sf -X POST $BASE/v1/sections -H 'content-type: application/json' --data-binary @"$WORK/section.json" \
  | python3 -c 'import json,sys; print(json.load(sys.stdin)["section_id"])')
# Warm the section's law objects and the exact strain cache, so every measured request is a cache hit.
curl -sf -X POST $BASE/v1/sections/$ID/stiffness -H 'content-type: application/json' --data-binary @"$WORK/stiff16.json" >/dev/null
curl -sf -X POST $BASE/v1/sections/$ID/stiffness -H 'content-type: application/json' --data-binary @"$WORK/exact4.json" >/dev/null

cat > "$WORK/post.lua" <<'LUA'
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
local f = io.open(os.getenv("BODY"), "r"); wrk.body = f:read("*a"); f:close()
LUA

run() { # name path conns [body]
  local name=$1 path=$2 c=$3 body=${4:-}
  local t=$(( c < 2 ? 1 : 2 ))
  local args=(-t$t -c$c -d${DUR}s --latency)
  local res
  if [ -n "$body" ]; then res=$(BODY=$body wrk "${args[@]}" -s "$WORK/post.lua" "$BASE$path"); else res=$(wrk "${args[@]}" "$BASE$path"); fi
  echo "$res" >>"$WORK/wrk.log"
  python3 - "$name" "$c" <<PY
import re, sys
t = """$res"""
def lat(p):
    m = re.search(r"^\s+%s%%\s+([\d.]+)(us|ms|s)" % p, t, re.M)
    v, u = float(m.group(1)), m.group(2)
    return v * {"us": 1e-3, "ms": 1.0, "s": 1e3}[u]
rps = float(re.search(r"Requests/sec:\s+([\d.]+)", t).group(1))
n = re.search(r"(\d+) requests in", t).group(1)
errs = re.search(r"Non-2xx or 3xx responses: (\d+)", t)
errs = errs.group(1) if errs else "0"
print(f"| {sys.argv[1]} | {sys.argv[2]} | {rps:,.0f} | {lat(50):.2f} | {lat(99):.2f} | {n} | {errs} |")
PY
}

{
  echo "# section-service HTTP benchmark"
  echo
  echo "Reproduce: \`bench/section-service-http.sh $BIN $DUR\` (wrk on loopback, ${DUR} s per row, server \`--workers 2\`)."
  echo
  echo "Machine: $(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)); load average at start: $(cut -d' ' -f1-3 /proc/loadavg)."
  echo "Section: 10x10 Q8 square 0.1 m (341 nodes), cached. Client (wrk) and server share the same cores."
  echo
  echo "## Cached requests"
  echo
  echo "| request | connections | req/s | p50 ms | p99 ms | requests | non-2xx |"
  echo "|---|---:|---:|---:|---:|---:|---:|"
  for c in 1 8 64; do run "GET /v1/sections/{id}" /v1/sections/$ID $c; done
  for c in 1 8 64; do run "POST stiffness, 16 trapeze states, all outputs" /v1/sections/$ID/stiffness $c "$WORK/stiff16.json"; done
  for c in 1 8 64; do run "POST stiffness, 4 exact states (strain cache hits)" /v1/sections/$ID/stiffness $c "$WORK/exact4.json"; done
  echo
  echo "## One 100 000-state trapeze batch, end to end (curl), server-side split"
  echo
  echo "| outputs | request MB | response MB | end to end s | server parse ms | server compute ms | server serialize ms |"
  echo "|---|---:|---:|---:|---:|---:|---:|"
  for kind in forces all; do
    for rep in 1 2; do
      f="$WORK/big_$kind.json"
      hdr="$WORK/h_$kind"
      stats=$(curl -s -o "$WORK/resp.json" -D "$hdr" -w '%{time_total} %{size_download}' -X POST \
        $BASE/v1/sections/$ID/stiffness -H 'content-type: application/json' --data-binary @"$f")
      [ $rep = 2 ] || continue
      timing=$(grep -i '^server-timing' "$hdr" | tr -d '\r')
      python3 - "$kind" "$(stat -c %s "$f")" "$stats" "$timing" <<'PY'
import re, sys
kind, req, stats, timing = sys.argv[1:]
t, size = stats.split()
d = dict(re.findall(r"(\w+);dur=([\d.]+)", timing))
print(f"| {'forces' if kind == 'forces' else 'forces, tangent, secant'} | {int(req)/1e6:.1f} | {int(size)/1e6:.1f} | {float(t):.3f} | {float(d['parse']):.0f} | {float(d['compute']):.0f} | {float(d['serialize']):.0f} |")
PY
    done
  done
  echo
  echo "Load average at end: $(cut -d' ' -f1-3 /proc/loadavg)."
} >"$OUT"
cat "$OUT"
