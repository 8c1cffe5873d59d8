#!/usr/bin/env python3
"""Renders the multi-photo sample: a known height field (a riveted, grooved plate with a gentle dent) lit by six
distant lights, Lambertian with attached shadows, saved as 8-bit sRGB PNG "photos" plus lights.json and the graph
multi_photo.json. Deterministic; needs only numpy. Run:  /usr/bin/python3 samples/multi_photo/generate.py

Conventions (SPEC 1 and 3): image row 0 is the top; the frame is x right, y up the image, z toward the camera.
The height map h (0..1) with depth `DEPTH` (texture widths) has heights Z = DEPTH * W * h texels, normal
normalize(-dZ/dx, -dZ/dy, 1)."""
import json
import os
import struct
import zlib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SIZE = 192
DEPTH = 0.03  # height range in texture widths: 0.03 * 192 = 5.8 texels of relief
LIGHTS = [  # (azimuth, elevation) in degrees; azimuth 0 = from the right (+x), 90 = from the top (+y)
    (20, 50), (80, 40), (140, 55), (200, 45), (260, 60), (320, 40)]


def height_field(n):
    y, x = np.mgrid[0:n, 0:n].astype(np.float64) + 0.5
    u, v = x / n, 1.0 - y / n
    h = 0.35 + 0.08 * np.sin(2 * np.pi * 2 * u) * np.cos(2 * np.pi * 1 * v)   # gentle waviness
    d = np.hypot(u - 0.62, v - 0.40)
    h -= 0.18 * np.exp(-(d / 0.16) ** 2)                                       # a dent
    for cu in (0.2, 0.8):                                                      # rivets (spherical caps)
        for cv in (0.2, 0.8):
            r = np.hypot(u - cu, v - cv) / 0.07
            h += 0.45 * np.sqrt(np.clip(1 - r * r, 0, 1))
    g = np.abs(((u + v) * 4) % 1.0 - 0.5)                                      # diagonal grooves
    h -= 0.12 * np.clip(1 - g / 0.06, 0, 1) ** 2
    h -= h.min()
    return h / h.max()


def albedo_field(n):
    y, x = np.mgrid[0:n, 0:n].astype(np.float64) + 0.5
    u, v = x / n, 1.0 - y / n
    rust = 0.5 + 0.5 * np.sin(9 * u + 3 * np.sin(7 * v)) * np.cos(5 * v + 2 * u)
    base = np.array([0.55, 0.56, 0.58])
    orange = np.array([0.45, 0.22, 0.08])
    w = np.clip((rust - 0.55) * 3, 0, 1)[..., None]
    return base * (1 - w) + orange * w


def normals(h):
    z = DEPTH * h.shape[1] * h
    zp = np.pad(z, 1, mode="edge")
    dzdx = (zp[1:-1, 2:] - zp[1:-1, :-2]) / 2.0
    dzdy = (zp[:-2, 1:-1] - zp[2:, 1:-1]) / 2.0  # y up: the row above minus the row below
    n = np.stack([-dzdx, -dzdy, np.ones_like(z)], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def srgb_encode(x):
    x = np.clip(x, 0, 1)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def write_png(path, img, bits=8):
    h, w = img.shape[:2]
    c = 1 if img.ndim == 2 else img.shape[2]
    if bits == 8:
        data = np.round(np.clip(img, 0, 1) * 255).astype(">u1")
    else:
        data = np.round(np.clip(img, 0, 1) * 65535).astype(">u2")
    data = data.reshape(h, w * c)
    raw = b"".join(b"\x00" + data[r].tobytes() for r in range(h))
    ctype = {1: 0, 3: 2, 4: 6}[c]

    def chunk(tag, payload):
        return struct.pack(">I", len(payload)) + tag + payload + struct.pack(">I", zlib.crc32(tag + payload))

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, bits, ctype, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(raw, 9)))
        f.write(chunk(b"IEND", b""))


def main():
    h = height_field(SIZE)
    n = normals(h)
    albedo = albedo_field(SIZE)
    entries = []
    for k, (az, el) in enumerate(LIGHTS):
        a, e = np.radians(az), np.radians(el)
        d = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
        intensity = 1.0 + 0.1 * (k % 3)
        shade = np.clip(n @ d, 0, None)[..., None]
        linear = albedo * intensity * shade
        name = "photo_%02d.png" % k
        write_png(os.path.join(HERE, name), srgb_encode(linear))
        entries.append({"file": name, "direction": [round(float(c), 6) for c in d], "intensity": intensity,
                        "azimuth_deg": az, "elevation_deg": el})
    write_png(os.path.join(HERE, "height_truth.png"), h, bits=16)
    with open(os.path.join(HERE, "lights.json"), "w") as f:
        json.dump({"description": "Synthetic photos from generate.py; directions from the surface toward the "
                   "light, x right, y up the image, z toward the camera.", "images": entries}, f, indent=2)
    nodes = {}
    inputs = {}
    for k in range(len(LIGHTS)):
        nodes["photo_%d" % k] = {"type": "load_image", "params": {"file": "photo_%02d.png" % k, "kind": "color"}}
        inputs["image_%d" % k] = "photo_%d.image" % k
    nodes["ps"] = {"type": "photometric_stereo", "inputs": inputs, "params": {"lights": "lights.json"}}
    nodes["height"] = {"type": "normal_integrate", "inputs": {"normal": "ps.normal"},
                       "params": {"method": "dct", "normalize": True}}
    nodes["material"] = {"type": "material_assemble",
                         "inputs": {"diffuse": "ps.albedo", "height": "height.height"},
                         "params": {"depth": DEPTH}}
    nodes["preview"] = {"type": "object_preview", "inputs": {"material": "material.material"},
                        "params": {"shape": "plane", "size": 256}}
    nodes["save"] = {"type": "save_material", "inputs": {"material": "material.material"},
                     "params": {"dir": "../../out/multi_photo.material"}}
    graph = {"matgraph_graph": 1,
             "description": "Several photos under known lights -> photometric stereo (normals, albedo) -> DCT "
                            "normal integration (height) -> material -> preview. The material depth %.3g is the "
                            "depth the photos were rendered with; height.depth reports the measured one." % DEPTH,
             "nodes": nodes,
             "outputs": {"normal": "ps.normal", "albedo": "ps.albedo", "valid": "ps.valid",
                         "height": "height.height", "depth": "height.depth", "material": "material.material",
                         "preview": "preview.image", "saved": "save.dir"}}
    with open(os.path.join(HERE, "multi_photo.json"), "w") as f:
        json.dump(graph, f, indent=2)


if __name__ == "__main__":
    main()
