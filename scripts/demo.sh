#!/usr/bin/env bash
# make demo — the main job end to end, on a synthetic front-crawl session:
#   render a scene → serve it as a camera (replay device) → record with poolcapd, started and
#   stopped through poolcapctl → serve the session with poolcap-syncd on loopback → pull it into
#   the laptop library with poolcap sync → run every analysis stage → the coach's report.
# Everything it makes goes to out/demo/ (removed at the start of each run). DEMO_SEED renders
# another scene (default 1) and DEMO_OUT puts it elsewhere: make bench-recordings runs several.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${POOLCAP_BUILD:-build}
BUILD=$(cd "$BUILD" && pwd)
OUT=${DEMO_OUT:-out/demo}
SEED=${DEMO_SEED:-1}
PC=.venv/bin/poolcap
REPLAY=$BUILD/replay/libpoolcap-v4l2replay.so
rm -rf "$OUT"
mkdir -p "$OUT"/{device/state,device/sessions,run,library}
OUT=$(cd "$OUT" && pwd)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; }
trap cleanup EXIT
step() { printf '\n\033[1m== %s\033[0m\n' "$*"; }
wait_for() { # wait_for FILE SECONDS
  for _ in $(seq $(( $2 * 10 ))); do [ -e "$1" ] && return 0; sleep 0.1; done
  echo "demo: $1 did not appear within $2 s" >&2; return 1
}

step "1/6 render a front-crawl scene: 17 s, 1280x720 MJPEG, 120 fps, bubbles, surface, caustics"
$PC synth --profile front_crawl --seconds 17 --fps 120 --size 1280x720 --format mjpeg --seed "$SEED" \
  --height-px 300 --speed 0.8 --athlete-height 1.75 \
  -o "$OUT/scene"

step "2/6 the replay device: standard V4L2 clients see a UVC camera"
export POOLCAP_REPLAY_FILE=$OUT/scene.v4l2rec POOLCAP_REPLAY_DEVICE=/dev/video0
LD_PRELOAD=$REPLAY v4l2-ctl -d /dev/video0 --info --get-fmt-video --get-parm | sed 's/^/  /'
LD_PRELOAD=$REPLAY POOLCAP_REPLAY_PACE=unpaced ffmpeg -hide_banner -loglevel error -f v4l2 \
  -input_format mjpeg -i /dev/video0 -frames:v 30 -f framemd5 - | tail -n 2 | sed 's/^/  ffmpeg decoded: /'

step "3/6 record: poolcapd on the replayed camera, started and stopped with poolcapctl"
# At the pool the water line is set once when the camera is mounted; here it comes from the
# scene's truth (its highest wave crest, plus a margin), as camera pixels 'x,y x,y'.
surface=$(.venv/bin/python -c "
import numpy as np; w = np.load('$OUT/scene.truth.npz')['water_line_v']; y = float(np.max(w)) + 4
print(f'0,{y:.0f} {w.shape[-1] - 1},{y:.0f}')")
echo "  water line: $surface"
cat > "$OUT/poolcapd.conf" <<CONF
[camera]
device = /dev/video0
[processing]
size = 640x360
surface = $surface
[store]
root = $OUT/device/sessions
reserve_mb = 16
[daemon]
state_dir = $OUT/device/state
control_socket = $OUT/run/control.sock
device_id = demo-device
CONF
CTL="$BUILD/poolcapd/poolcapctl --socket $OUT/run/control.sock"
LD_PRELOAD=$REPLAY POOLCAP_REPLAY_PACE=timestamps "$BUILD/poolcapd/poolcapd" --config "$OUT/poolcapd.conf" \
  > "$OUT/poolcapd.log" 2>&1 &
pids+=($!)
wait_for "$OUT/run/control.sock" 20
sleep 4                                   # the background model learns the empty pool
$CTL start --athlete "demo swimmer"
sleep 7
$CTL mark "turn"
sleep 5
$CTL status | sed 's/^/  /'
$CTL stop
$CTL list | sed 's/^/  /'

step "4/6 sync: poolcap-syncd serves the session on loopback; poolcap sync pulls it"
"$BUILD/syncd/poolcap-syncd" --store "$OUT/device/sessions" --state-dir "$OUT/device/state" \
  --listen 127.0.0.1 --port 0 --port-file "$OUT/run/syncd.port" > "$OUT/syncd.log" 2>&1 &
pids+=($!)
wait_for "$OUT/run/syncd.port" 10
PORT=$(cat "$OUT/run/syncd.port")
$PC sync --device "http://127.0.0.1:$PORT" --token-file "$OUT/device/state/sync-token" \
  --library "$OUT/library"
SESSION=$(find "$OUT/library" -mindepth 1 -maxdepth 1 -type d -name '20*' | sort | tail -n 1)
[ -n "$SESSION" ] || { echo "demo: no session arrived in the library" >&2; exit 1; }

step "5/6 analysis: model → register → sides → fill → calib → kinematics → swum → report"
# The scene's swimmer is 1.75 m tall: the calibration scales from the athlete's height. SWUM takes
# the upper limbs' 3D rotations from Swumsuit's standard crawl where the shared data has it.
cat > "$OUT/params.toml" <<TOML
[calib]
athlete_height_m = 1.75
[swum]
height_m = 1.75
TOML
ref=../shared/data/swumsuit-standard-crawl
[ -d "$ref" ] && echo "reference = \"$(cd "$ref" && pwd)\"" >> "$OUT/params.toml"
# The body model: the coach clicks the joints of one key frame (the thesis made its model by
# hand). The demo picks the key frame as the model stage would and, having no coach, takes the
# clicks from the scene's truth (scripts/demo_clicks.py).
$PC analyze "$SESSION" --params "$OUT/params.toml" --stages model
key=$(.venv/bin/python -c "import json; print(json.load(open('$SESSION/analysis/model/stage.json'))['key_sequence'])")
.venv/bin/python scripts/demo_clicks.py "$OUT/scene.truth.npz" "$key" 0.5 > "$OUT/clicks.json"
# the profile's capsules between the clicked joints (like legs, so the tracker may exchange them
# where they cross: register.track, SWEEPS), not the key frame's outline split among them
printf '[model]\nmethod = "joints"\njoints = "%s"\nkey_sequence = %s\nshapes = "template"\n' "$OUT/clicks.json" "$key" >> "$OUT/params.toml"
status=0
$PC analyze "$SESSION" --params "$OUT/params.toml" || status=$?

step "6/6 the coach's report"
report="$SESSION/analysis/report/report.html"
[ -s "$report" ] || { echo "demo: no report was made" >&2; exit 1; }
echo "  $report"
.venv/bin/python - "$SESSION" <<'PY'
import json, pathlib, sys
root = pathlib.Path(sys.argv[1]) / "analysis"
for d in sorted(p for p in root.iterdir() if (p / "stage.json").is_file()):
    r = json.loads((d / "stage.json").read_text())
    what = r.get("error") or r.get("skipped") or ", ".join(
        f"{k}={v:.3g}" for k, v in (r.get("summary") or {}).items() if isinstance(v, (int, float)))
    print(f"  {d.name:11s} {'FAILED' if r.get('error') else 'skipped' if r.get('skipped') else 'ok':8s} {what}"[:160])
PY
if [ "$status" -ne 0 ]; then
  echo "  (some stages did not succeed on this session: the report shows which and why)"
fi
