#!/usr/bin/env bash
# Makes the media scenes' compressed phase functions and the README's render of the fog scene:
# - assets/scenes/fog_phase.wvr: the `fog` preset's spectral Mie phase function, μ-only, 64:1
#   (the IES room's fog);
# - assets/scenes/hazy_phase.wvr: Nishita's hazy Mie, monochrome, in the μ-only form at every
#   wavelength (`--mu-only`), Haar spectra at 32:1 (so that it stays the same at every
#   wavelength to 1e-4, which Mitsuba's `tabphase` needs): the tabulated-phase Cornell box
#   compared with Mitsuba 3 (assets/scenes/cornell_box_tabphase.json).
# Usage: bash tools/fog_scene.sh [SPP]
set -euo pipefail
cd "$(dirname "$0")/.."
spp="${1:-256}"
cargo build --release -p waverad-app
w=target/release/waverad
"$w" compress fog --kind phase --grid 380:780:10 --ratio 64 --timing-evals 0 \
    -o assets/scenes/fog_phase.wvr
"$w" compress hazy --kind phase --mu-only --grid 380:780:10 --basis haar --ratio 32 \
    --timing-evals 0 -o assets/scenes/hazy_phase.wvr
"$w" render assets/scenes/ies_room_fog.json --spp "$spp" --out screenshots/render_ies_room_fog.png
