#!/usr/bin/env python3
"""A flat glTF grid (POSITION and u32 indices only, glTF's default material) and a 320x180
scene that draws it: the loading benchmark of docs/benchmarks.md.

    gen_grid.py CELLS OUT_DIR    # 2 * CELLS^2 triangles: 316 -> 200 k, 1000 -> 2 M, 2236 -> 10 M
"""
import json
import os
import sys
from array import array

k = int(sys.argv[1])
out = sys.argv[2]
os.makedirs(out, exist_ok=True)
n = k + 1
xs = [-1.0 + 2.0 * j / k for j in range(n)]
pos = array("f")
for z in xs:
    for x in xs:
        pos.extend((x, 0.0, z))
idx = array("I")
for j in range(k):
    for i in range(k):
        a = j * n + i
        b, c, d = a + 1, a + n, a + n + 1
        idx.extend((a, c, b, b, c, d))  # counter-clockwise seen from +Y
pb, ib = pos.tobytes(), idx.tobytes()
name = f"grid{k}"
with open(os.path.join(out, name + ".bin"), "wb") as f:
    f.write(pb + ib)
gltf = {
    "asset": {"version": "2.0"},
    "scene": 0,
    "scenes": [{"nodes": [0]}],
    "nodes": [{"mesh": 0}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
    "buffers": [{"uri": name + ".bin", "byteLength": len(pb) + len(ib)}],
    "bufferViews": [
        {"buffer": 0, "byteOffset": 0, "byteLength": len(pb)},
        {"buffer": 0, "byteOffset": len(pb), "byteLength": len(ib)},
    ],
    "accessors": [
        {"bufferView": 0, "componentType": 5126, "count": n * n, "type": "VEC3",
         "min": [-1, 0, -1], "max": [1, 0, 1]},
        {"bufferView": 1, "componentType": 5125, "count": len(idx), "type": "SCALAR"},
    ],
}
with open(os.path.join(out, name + ".gltf"), "w") as f:
    json.dump(gltf, f)
with open(os.path.join(out, name + ".toml"), "w") as f:
    f.write(
        "[output]\nwidth = 320\nheight = 180\n"
        "[camera]\nposition = [0.0, 2.0, 2.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y = 50.0\n"
        '[[lights]]\nkind = "directional"\ndirection = [-0.3, -1.0, -0.4]\n'
        f'[[objects]]\ngltf = "{name}.gltf"\n'
    )
