#!/usr/bin/env bash
# Runs the real inspector window under Xvfb (wgpu on lavapipe when there is no GPU), drives it
# with xdotool as a user would, and saves screenshots/gui_*.png for the README.
#
# Needs: xvfb xauth mesa-vulkan-drivers libvulkan1 libxkbcommon-x11-0 libxcursor1 libxrandr2
# libxi6 imagemagick x11-utils xdotool (the list in .ci/run). Usage: tools/screenshots.sh
# (from anywhere; builds the release binary first).
set -euo pipefail
cd "$(dirname "$0")/.."

cargo build --release -p waverad-app --bin waverad
bin="$PWD/target/release/waverad"
out="$PWD/screenshots"
mkdir -p "$out"

run="$(mktemp -d)"
display=":${SCREENSHOT_DISPLAY:-99}"
Xvfb "$display" -screen 0 1280x800x24 -nolisten tcp >/dev/null 2>&1 &
xvfb=$!
app=""
cleanup() {
    [ -n "$app" ] && kill "$app" 2>/dev/null || true
    kill "$xvfb" 2>/dev/null || true
    rm -rf "$run"
}
trap cleanup EXIT
sleep 1

# A fresh HOME: no persisted settings from an earlier run.
export DISPLAY="$display" XDG_RUNTIME_DIR="$run" HOME="$run" XDG_DATA_HOME="$run/data" XDG_CONFIG_HOME="$run/config"
chmod 700 "$run"
"$bin" >"$run/app.log" 2>&1 &
app=$!

win=""
for _ in $(seq 1 120); do
    win="$(xdotool search --name 'waverad inspector' 2>/dev/null | head -n1 || true)"
    [ -n "$win" ] && break
    sleep 0.5
done
if [ -z "$win" ]; then
    echo "the window did not open; log:" >&2
    cat "$run/app.log" >&2
    exit 1
fi
xdotool windowfocus "$win" 2>/dev/null || true

shot() { import -window root "$out/gui_$1.png"; echo "screenshots/gui_$1.png"; }
key() { xdotool key --clearmodifiers "$1"; sleep "${2:-1}"; }
# A slider drag as xdotool can do it (a plain click does not move egui sliders).
drag() {
    xdotool mousemove "$1" "$2"; sleep 0.2; xdotool mousedown 1; sleep 0.15
    xdotool mousemove "$3" "$4"; sleep 0.2; xdotool mouseup 1
}

# The bundled data loads in the background; the first screen is the BRDF's sphere view.
sleep "${SCREENSHOT_WAIT:-25}"
shot main
key ctrl+2 2; shot spectrum
key ctrl+4 12; shot preview
key ctrl+3 3; shot error
key ctrl+5 2; shot teaching
# The luminaire (second in the list): sphere view, then move its directions threshold.
key ctrl+1 1; key ctrl+Down 4; shot luminaire
drag 1090 "${SLIDER_Y:-252}" 1180 "${SLIDER_Y:-252}"; sleep 4; shot threshold
echo "log:"; cat "$run/app.log"
