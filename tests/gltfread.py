"""A small glTF 2.0 reader written from the specification, independent of the exporter's
library: the file's JSON and buffers decoded with struct and numpy, and linear blend
skinning, animation sampling and morph targets evaluated from what was read."""
import base64
import json
import struct
from pathlib import Path

import numpy as np

_DTYPES = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32,
           5126: np.float32}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


class Gltf:
    def __init__(self, path):
        data = Path(path).read_bytes()
        if data[:4] == b"glTF":
            magic, version, length = struct.unpack_from("<4sII", data, 0)
            assert version == 2 and length == len(data)
            json_len, json_type = struct.unpack_from("<II", data, 12)
            assert json_type == 0x4E4F534A
            self.json = json.loads(data[20:20 + json_len])
            bin_at = 20 + json_len
            bin_len, bin_type = struct.unpack_from("<II", data, bin_at)
            assert bin_type == 0x004E4942
            self.buffers = [data[bin_at + 8:bin_at + 8 + bin_len]]
        else:
            self.json = json.loads(data)
            self.buffers = []
            for buf in self.json["buffers"]:
                head, payload = buf["uri"].split(",", 1)
                assert head.endswith(";base64")
                self.buffers.append(base64.b64decode(payload))

    def view_bytes(self, index):
        view = self.json["bufferViews"][index]
        start = view.get("byteOffset", 0)
        return self.buffers[view["buffer"]][start:start + view["byteLength"]]

    def accessor(self, index):
        """(count, width) array (MAT4 as (count, 4, 4), row = matrix row)."""
        acc = self.json["accessors"][index]
        assert "byteStride" not in self.json["bufferViews"][acc["bufferView"]]
        width = _WIDTH[acc["type"]]
        raw = np.frombuffer(self.view_bytes(acc["bufferView"]), dtype=_DTYPES[acc["componentType"]],
                            count=acc["count"] * width, offset=acc.get("byteOffset", 0))
        out = raw.reshape(acc["count"], width)
        if acc["type"] == "MAT4":
            return out.reshape(-1, 4, 4).transpose(0, 2, 1)  # stored column-major
        return out

    def node(self, name):
        return next(i for i, n in enumerate(self.json["nodes"]) if n.get("name") == name)

    def primitive(self, mesh_name):
        mesh = next(m for m in self.json["meshes"] if m["name"] == mesh_name)
        return mesh["primitives"][0]

    # --- animation ----------------------------------------------------------------------

    def channel_value(self, node, path, t):
        """A LINEAR channel of the first animation sampled at time ``t`` (clamped)."""
        anim = self.json["animations"][0]
        for channel in anim["channels"]:
            if channel["target"] == {"node": node, "path": path}:
                sampler = anim["samplers"][channel["sampler"]]
                assert sampler["interpolation"] == "LINEAR"
                times = self.accessor(sampler["input"])[:, 0].astype(np.float64)
                values = self.accessor(sampler["output"]).astype(np.float64)
                values = values.reshape(len(times), -1)
                t = float(np.clip(t, times[0], times[-1]))
                k = min(int(np.searchsorted(times, t, side="right")) - 1, len(times) - 2)
                u = (t - times[k]) / (times[k + 1] - times[k])
                return (1 - u) * values[k] + u * values[k + 1]
        return None

    # --- skinning -----------------------------------------------------------------------

    def _local(self, node, t):
        """4x4 local matrix of a node (translation/rotation/scale, or animated)."""
        n = self.json["nodes"][node]
        assert "matrix" not in n and "rotation" not in n and "scale" not in n
        translation = np.asarray(n.get("translation", [0.0, 0.0, 0.0]), np.float64)
        if t is not None and "animations" in self.json:
            animated = self.channel_value(node, "translation", t)
            if animated is not None:
                translation = animated
        m = np.eye(4)
        m[:3, 3] = translation
        return m

    def _global(self, node, t):
        parents = {c: i for i, n in enumerate(self.json["nodes"]) for c in n.get("children", [])}
        m = self._local(node, t)
        while node in parents:
            node = parents[node]
            m = self._local(node, t) @ m
        return m

    def skinned_positions(self, mesh_node_name, t=None):
        """Linear blend skinning of a skinned mesh node (glTF 2.0, 3.7.3), at time ``t``
        (None: the nodes' own transforms, the rest pose)."""
        node = self.json["nodes"][self.node(mesh_node_name)]
        skin = self.json["skins"][node["skin"]]
        prim = self.json["meshes"][node["mesh"]]["primitives"][0]
        inverse_bind = self.accessor(skin["inverseBindMatrices"]).astype(np.float64)
        joint_mats = np.stack([self._global(j, t) @ ib
                               for j, ib in zip(skin["joints"], inverse_bind)])
        pos = self.accessor(prim["attributes"]["POSITION"]).astype(np.float64)
        hom = np.concatenate([pos, np.ones((len(pos), 1))], axis=1)
        out = np.zeros((len(pos), 4))
        s = 0
        while f"JOINTS_{s}" in prim["attributes"]:
            joints = self.accessor(prim["attributes"][f"JOINTS_{s}"]).astype(np.int64)
            weights = self.accessor(prim["attributes"][f"WEIGHTS_{s}"]).astype(np.float64)
            for c in range(4):
                out += weights[:, c:c + 1] * np.einsum("nij,nj->ni", joint_mats[joints[:, c]],
                                                       hom)
            s += 1
        return out[:, :3]

    def morphed_positions(self, mesh_node_name, t):
        """Base positions plus the morph targets weighted by the animation at ``t``."""
        index = self.node(mesh_node_name)
        node = self.json["nodes"][index]
        mesh = self.json["meshes"][node["mesh"]]
        prim = mesh["primitives"][0]
        weights = self.channel_value(index, "weights", t)
        if weights is None:
            weights = np.asarray(mesh.get("weights", [0.0] * len(prim["targets"])))
        pos = self.accessor(prim["attributes"]["POSITION"]).astype(np.float64)
        for w, target in zip(weights, prim["targets"]):
            pos = pos + w * self.accessor(target["POSITION"]).astype(np.float64)
        return pos
