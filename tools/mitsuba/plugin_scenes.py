"""The waverad scenes the Mitsuba plugin checks render (python/tests/test_mitsuba.py,
tools/mitsuba/plugin_throughput.py), as waverad scene dicts (core/src/io/scene.rs) that
tools/mitsuba/scene.py translates."""


def lit_floor(edf_asset, size, spp):
    """A white floor seen from above, lit by a luminaire with an EDF asset, tilted: direct
    light only (max_depth 2)."""
    return {
        "camera": {"position": [0, 4.0, 0.0001], "look_at": [0, 0, 0], "up": [0, 0, -1],
                   "fov_deg": 70},
        "render": {"width": size, "height": size, "spp": spp, "grid": "380:780:5",
                   "max_depth": 2},
        "materials": {"white": {"type": "lambertian", "reflectance": 0.8}},
        "shapes": [{"type": "quad", "corner": [-3, 0, 3], "edge_u": [6, 0, 0],
                    "edge_v": [0, 0, -6], "material": "white"}],
        "lights": [{"type": "luminaire", "asset": str(edf_asset),
                    "position": [0.3, 2.5, -0.2], "rotation_deg": [20, 0, 10]}],
    }


def sphere_on_floor(brdf_asset, size, spp):
    """A sphere of a compressed BRDF asset on a grey floor under a square area light (D65),
    up to two bounces (max_depth 3)."""
    return {
        "camera": {"position": [0, 1.2, 4.0], "look_at": [0, 0.8, 0], "fov_deg": 30},
        "render": {"width": size, "height": size, "spp": spp, "grid": "380:780:5",
                   "max_depth": 3},
        "materials": {
            "grey": {"type": "lambertian", "reflectance": 0.5},
            "asset": {"type": "asset", "path": str(brdf_asset)},
            "lamp": {"type": "lambertian", "reflectance": 0.0},
        },
        "shapes": [
            {"type": "sphere", "center": [0, 0.8, 0], "radius": 0.8, "material": "asset"},
            {"type": "quad", "corner": [-4, 0, 4], "edge_u": [8, 0, 0], "edge_v": [0, 0, -8],
             "material": "grey"},
            # edge_u × edge_v points down (-y): the lamp emits onto the scene.
            {"type": "quad", "corner": [-1, 3, -1], "edge_u": [2, 0, 0], "edge_v": [0, 0, 2],
             "material": "lamp"},
        ],
        "lights": [{"type": "area", "shape": 2, "spd": "D65", "scale": 0.05}],
    }
