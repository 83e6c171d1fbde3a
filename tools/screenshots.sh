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

# Waits up to a minute for the inspector's window; its id in $win (empty if none opened).
wait_window() {
    win=""
    for _ in $(seq 1 120); do
        win="$(xdotool search --name 'waverad inspector' 2>/dev/null | head -n1 || true)"
        [ -n "$win" ] && break
        sleep 0.5
    done
}
wait_window
if [ -z "$win" ]; then
    echo "the window did not open; log:" >&2
    cat "$run/app.log" >&2
    exit 1
fi
xdotool windowfocus "$win" 2>/dev/null || true

shot() {
    xdotool mousemove 1200 792; sleep 0.6  # park the pointer on the status bar (no tooltip)
    import -window root "$out/gui_$1.png"; echo "screenshots/gui_$1.png"
}
# A click as egui takes it from xdotool: move, press, release.
click() { xdotool mousemove "$1" "$2"; sleep 0.2; xdotool mousedown 1; sleep 0.12; xdotool mouseup 1; sleep "${3:-1}"; }
# A slider drag as xdotool can do it (a plain click does not move egui sliders).
drag() {
    xdotool mousemove "$1" "$2"; sleep 0.2; xdotool mousedown 1; sleep 0.15
    xdotool mousemove "$3" "$4"; sleep 0.2; xdotool mouseup 1
}

# Positions in the 1280×800 window: the view tabs along the top of the central area, the
# quantities in the left list, the first threshold slider in the right panel.
tab_sphere=(316 43); tab_spectrum=(388 43); tab_error=(455 43); tab_preview=(517 43); tab_teaching=(589 43)

# The bundled data loads in the background; the first screen is the BRDF's sphere view.
sleep "${SCREENSHOT_WAIT:-25}"
shot main
click "${tab_spectrum[@]}" 2; shot spectrum
click "${tab_preview[@]}" 15; shot preview
click "${tab_error[@]}" 3; shot error
click "${tab_teaching[@]}" 2; click 391 121 1; shot teaching
# Teaching on the sphere: the lobe's octahedral levels, dragged to level 2.
click 470 75 2; drag 292 98 336 98; sleep 1; shot teaching_sphere
# The nesting: remove the picked incoming coefficient, then look one level in.
click 655 75 3; click 390 398 2; shot teaching_nesting
click 390 398 1; click 330 75 1
# The luminaire (second in the list): sphere view, then drag its target ratio up.
click "${tab_sphere[@]}" 1; click 100 123 4; shot luminaire
drag 1053 "${SLIDER_Y:-102}" 1080 "${SLIDER_Y:-102}"; sleep 4; shot threshold
# The phase function (third in the list): its beam preview.
click "${tab_preview[@]}" 1; click 100 181 15; shot preview_phase
# A spectrum (ColorChecker red, fourth in the list) with its basis chosen by ΔE2000.
click 100 240 3; click "${tab_spectrum[@]}" 2; click 1060 221 1; click 1060 290 4; shot spectrum_criterion
# A μ-only phase function asset (the spectral fog the IES room uses) opened on its own: its
# curves in the Spectrum view.
kill "$app" 2>/dev/null || true; wait "$app" 2>/dev/null || true
"$bin" gui assets/scenes/fog_phase.wvr >>"$run/app.log" 2>&1 &
app=$!
wait_window
sleep 6
click "${tab_spectrum[@]}" 3; shot phase_mu
echo "log:"; cat "$run/app.log"
