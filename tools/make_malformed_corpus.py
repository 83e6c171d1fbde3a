#!/usr/bin/env python3
"""Write the malformed-input corpus under tests/data/malformed/ (hand-made bad inputs for every
reader). The expected error for each file is in tests/data/malformed/EXPECTED.tsv, checked by
tests/malformed_corpus.rs. Binary files are derived from a valid asset the test suite writes,
so this script only makes the text and raw binary cases.
Usage: python3 tools/make_malformed_corpus.py
"""
import os
import struct

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
D = os.path.join(ROOT, "tests/data/malformed")
os.makedirs(D, exist_ok=True)


def w(name, data):
    mode = "wb" if isinstance(data, bytes) else "w"
    with open(os.path.join(D, name), mode) as f:
        f.write(data)


# Spectra.
w("spectrum_text.csv", "wavelength_nm,value\n400,0.5\n405,abc\n")
w("spectrum_nan.csv", "wavelength_nm,value\n400,0.5\n405,nan\n")
w("spectrum_ragged.csv", "wavelength_nm,a,b\n400,0.5,0.4\n405,0.6\n")
w("spectrum_duplicate.csv", "wavelength_nm,value\n400,0.5\n400,0.6\n")
w("spectrum_decreasing.csv", "wavelength_nm,value\n410,0.5\n400,0.6\n")
w("spectrum_empty.csv", "# nothing here\n\n")
w("spectrum_odd.spd", "400 0.5\n410\n")
w("spectrum_inf.spd", "400 0.5 410 inf\n")
# Assets (raw).
w("asset_not_an_asset.wvr", b"PK\x03\x04 this is a zip file, not an asset" + bytes(40))
w("asset_short.wvr", b"WAVERAD\x00\x01\x00")
w("asset_newer.wvr", b"WAVERAD\x00" + struct.pack("<HHI", 7, 0, 0) + bytes(20))
w("asset_huge_header.wvr", b"WAVERAD\x00" + struct.pack("<HHI", 1, 0, 0xFFFFFFF0) + bytes(20))
# Scenes.
w("scene_unknown_field.json", '{ "camera": { "position": [0,0,1], "look_at": [0,0,0], "zoom": 2 } }')
w("scene_bad_reference.json", '{ "camera": { "position": [0,0,1], "look_at": [0,0,0] }, '
  '"shapes": [ { "type": "sphere", "center": [0,0,0], "radius": 1, "material": "nope" } ] }')
w("scene_syntax.json", '{ "camera": { "position": [0,0,1], ')
w("scene_missing_file.json", '{ "camera": { "position": [0,0,1], "look_at": [0,0,0] }, '
  '"materials": { "m": { "type": "asset", "path": "no/such/file.wvr" } } }')
w("scene_bad_light.json", '{ "camera": { "position": [0,0,1], "look_at": [0,0,0] }, '
  '"lights": [ { "type": "area", "shape": 3, "spd": "D65" } ] }')
w("scene_parallel_up.json", '{ "camera": { "position": [0,0,1], "look_at": [0,0,0], "up": [0,0,2] } }')
w("scene_zero_spp.json", '{ "camera": { "position": [0,0,1], "look_at": [0,0,0] }, '
  '"render": { "spp": 0 } }')
# BRDF tables.
w("brdf_fields.csv", "theta_i,phi_i,theta_o,phi_o,wavelength_nm,value\n0,0,0,0,400\n")
w("brdf_incomplete.csv", "0,0,0,0,400,0.1\n0,0,10,0,400,0.1\n0,0,0,0,500,0.1\n")
w("brdf_negative.csv", "0,0,0,0,400,-0.1\n")
# MERL: a header declaring absurd dimensions, and a truncated body.
w("merl_huge.binary", struct.pack("<iii", 90000, 90000, 180000))
w("merl_truncated.binary", struct.pack("<iii", 90, 90, 180) + bytes(1000))
w("merl_negative.binary", struct.pack("<iii", -90, 90, 180))
# RGL tensor files.
w("rgl_bad_magic.bsdf", b"not a tensor file at all" + bytes(100))
w("rgl_truncated.bsdf", b"tensor_file\x00\x01\x00" + struct.pack("<I", 12))
# Phase tables.
w("phase_text.csv", "angle_deg,value\n0,1.0\n10,x\n")
w("phase_decreasing.csv", "angle_deg,value\n10,1.0\n5,0.5\n")
# 5e-324 degrees is 0 in radians: two rows on one node.
w("phase_same_node.csv", "angle_deg,value\n0,1.0\n5e-324,2.0\n180,1.0\n")
# Each value is finite, the integral 2*pi*int p dmu is not.
w("phase_overflow.csv", "angle_deg,value\n0,1e308\n180,1e308\n")
# IES: a candela value whose product with the multiplier overflows; a TILT file that is a
# directory (a FIFO or a device is refused the same way, before it is opened).
IES_HEAD = "IESNA:LM-63-2002\n[TEST] malformed\n"
w("ies_overflow.ies", IES_HEAD + "TILT=NONE\n1 1000 10 3 1 1 2 0.1 0.1 0.0\n1 1 10\n"
  "0 45 90\n0\n1.7e308 100 10\n")
w("ies_tilt_directory.ies", IES_HEAD + "TILT=.\n1 1000 1 3 1 1 2 0.1 0.1 0.0\n1 1 10\n"
  "0 45 90\n0\n100 100 10\n")
print("written")
