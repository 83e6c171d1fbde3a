#!/usr/bin/env bash
# Makes the fog scene's compressed phase function (assets/scenes/fog_phase.wvr: the `fog`
# preset's spectral Mie phase function, μ-only, 64:1) and the README's render of the scene.
# Usage: bash tools/fog_scene.sh [SPP]
set -euo pipefail
cd "$(dirname "$0")/.."
spp="${1:-256}"
cargo build --release -p waverad-app
w=target/release/waverad
"$w" compress fog --kind phase --grid 380:780:10 --ratio 64 --timing-evals 0 \
    -o assets/scenes/fog_phase.wvr
"$w" render assets/scenes/ies_room_fog.json --spp "$spp" --out screenshots/render_ies_room_fog.png
