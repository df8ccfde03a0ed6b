#!/bin/sh
# `ld-cli eval PLAN` with the face detector and with `--no-face`, alternately, RUNS times (default
# 7); prints each run's wall time, then the medians and what the detector adds. The detector's
# sidecar is Python, so this measures the command as a user runs it (Python's start included);
# without the face model (`python -m ldcore.perception models fetch face`) it says so and stops.
# Usage: crates/ld-cli/benches/eval_face.sh PLAN_DIR [LD-CLI] [RUNS]
# PLAN_DIR is what `ld-cli plan PHOTO -n 2000 -k 12 -o PLAN_DIR` writes (plan.mcap, scene.npz).
set -eu
dir=$1
cli=${2:-target/release/ld-cli}
runs=${3:-7}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$cli" eval "$dir/plan.mcap" --scene "$dir/scene.npz" --json >"$tmp/first.json"
status=$(python3 -c 'import json, sys; f = json.load(open(sys.argv[1]))["face"]; print(f["status"] + (": " + f["why"] if f["why"] else ""))' "$tmp/first.json")
case $status in
  measured*|"no face in the photo"*) ;;
  *) echo "eval_face.sh: skipped, the face detector does not run here ($status)"; exit 0 ;;
esac
i=1
while [ "$i" -le "$runs" ]; do
  /usr/bin/time -f %e -o "$tmp/face$i" "$cli" eval "$dir/plan.mcap" --scene "$dir/scene.npz" --json >/dev/null
  /usr/bin/time -f %e -o "$tmp/noface$i" "$cli" eval "$dir/plan.mcap" --scene "$dir/scene.npz" --json --no-face >/dev/null
  echo "run $i: $(tail -n1 "$tmp/face$i") s with the face detector, $(tail -n1 "$tmp/noface$i") s with --no-face"
  i=$((i + 1))
done
python3 - "$tmp" "$runs" <<'PY'
import statistics, sys
tmp, runs = sys.argv[1], int(sys.argv[2])
med = {k: statistics.median(float(open(f"{tmp}/{k}{i}").read().split()[-1]) for i in range(1, runs + 1))
       for k in ("face", "noface")}
print(f"median of {runs}: {med['face']:.2f} s with the face detector, {med['noface']:.2f} s with "
      f"--no-face (the detector adds {med['face'] - med['noface']:.2f} s)")
PY
