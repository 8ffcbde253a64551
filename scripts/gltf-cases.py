#!/usr/bin/env python3
"""Writes glTF files that exercise the importer's corners (strips and fans, interleaved and
sparse accessors, morph targets, node hierarchies with TRS and mirroring, skinning with
unnormalized and zero weights, non-indexed primitives, u8 indices, a non-default scene)
into a folder, for scripts/check-gltf-cases.sh to bake with marrow and with the reference
implementation. A development tool: needs numpy."""
import base64, json, os, sys
import numpy as np

out = sys.argv[1] if len(sys.argv) > 1 else 'target/gltf-cases'
os.makedirs(out, exist_ok=True)


def sphere(n=16, m=10, r=1.0):
    V, UV = [], []
    for i in range(m + 1):
        th = np.pi * i / m
        for j in range(n + 1):
            ph = 2 * np.pi * (j % n) / n
            d = [0, 0, 1] if i == 0 else [0, 0, -1] if i == m else [np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)]
            V.append(np.array(d) * r)
            UV.append([j / n, i / m])
    F = []
    row = n + 1
    for i in range(m):
        for j in range(n):
            a = i * row + j; b = a + 1; c = a + row; d = c + 1
            if i != 0: F.append([a, c, b])
            if i != m - 1: F.append([b, c, d])
    return np.array(V, np.float32), np.array(UV, np.float32), np.array(F, np.uint32)


class G:
    def __init__(self):
        self.j = {'asset': {'version': '2.0'}, 'scenes': [{'nodes': []}], 'scene': 0, 'nodes': [], 'meshes': [],
                  'accessors': [], 'bufferViews': [], 'buffers': []}
        self.bin = bytearray()

    def view(self, data, stride=None):
        while len(self.bin) % 4: self.bin.append(0)
        v = {'buffer': 0, 'byteOffset': len(self.bin), 'byteLength': len(data)}
        if stride: v['byteStride'] = stride
        self.bin += data
        self.j['bufferViews'].append(v)
        return len(self.j['bufferViews']) - 1

    def acc(self, arr, typ, view=None, offset=0, count=None, extra=None):
        arr = np.asarray(arr)
        ct = {np.dtype(np.float32): 5126, np.dtype(np.uint32): 5125, np.dtype(np.uint16): 5123, np.dtype(np.uint8): 5121}[arr.dtype]
        if view is None: view = self.view(arr.tobytes())
        a = {'bufferView': view, 'byteOffset': offset, 'componentType': ct, 'count': int(count if count is not None else len(arr)), 'type': typ}
        if typ == 'VEC3' and arr.dtype == np.float32 and count is None:
            a['min'] = arr.min(0).tolist(); a['max'] = arr.max(0).tolist()
        if extra: a.update(extra)
        self.j['accessors'].append(a)
        return len(self.j['accessors']) - 1

    def mesh(self, prims, **kw):
        self.j['meshes'].append(dict(primitives=prims, **kw))
        return len(self.j['meshes']) - 1

    def node(self, root=True, **kw):
        self.j['nodes'].append(kw)
        i = len(self.j['nodes']) - 1
        if root: self.j['scenes'][0]['nodes'].append(i)
        return i

    def save(self, name, glb=False):
        if glb:
            self.j['buffers'] = [{'byteLength': len(self.bin)}]
            js = json.dumps(self.j).encode()
            js += b' ' * (-len(js) % 4)
            bn = bytes(self.bin) + b'\0' * (-len(self.bin) % 4)
            data = b'glTF' + np.array([2, 12 + 8 + len(js) + 8 + len(bn)], '<u4').tobytes()
            data += np.array([len(js)], '<u4').tobytes() + b'JSON' + js + np.array([len(bn)], '<u4').tobytes() + b'BIN\0' + bn
            open(os.path.join(out, name + '.glb'), 'wb').write(data)
        else:
            self.j['buffers'] = [{'byteLength': len(self.bin), 'uri': 'data:application/octet-stream;base64,' + base64.b64encode(bytes(self.bin)).decode()}]
            open(os.path.join(out, name + '.gltf'), 'w').write(json.dumps(self.j))


V, UV, F = sphere()

# 1. strips and fans: the sphere's bands as strips, its poles as fans
g = G()
p = g.acc(V, 'VEC3'); t = g.acc(UV, 'VEC2')
n, m, row = 16, 10, 17
prims = []
for i in range(1, m - 1):
    strip = []
    for j in range(n + 1):
        strip += [i * row + j, (i + 1) * row + j]
    prims.append({'attributes': {'POSITION': p, 'TEXCOORD_0': t}, 'indices': g.acc(np.array(strip, np.uint16), 'SCALAR'), 'mode': 5})
for pole, ring, rev in ((0, 1, True), (m * row, (m - 1) * row, False)):
    # welded pole: a fan from one pole vertex
    ringv = [ring + j for j in range(n + 1)]
    fan = [pole] + (ringv if not rev else ringv)
    prims.append({'attributes': {'POSITION': p, 'TEXCOORD_0': t}, 'indices': g.acc(np.array(fan, np.uint16), 'SCALAR'), 'mode': 6})
g.node(mesh=g.mesh(prims))
g.save('strips_fans')

# 2. interleaved positions and texture coordinates; u8 indices on a small part
g = G()
inter = np.hstack([V, UV]).astype(np.float32)
vw = g.view(inter.tobytes(), stride=20)
p = g.acc(V, 'VEC3', view=vw, offset=0, count=len(V), extra={'min': V.min(0).tolist(), 'max': V.max(0).tolist()})
t = g.acc(UV, 'VEC2', view=vw, offset=12, count=len(V))
g.node(mesh=g.mesh([{'attributes': {'POSITION': p, 'TEXCOORD_0': t}, 'indices': g.acc(F.ravel(), 'SCALAR')}]))
# a tetrahedron with u8 indices, moved aside
TV = np.array([[3, 0, 0], [4, 0, 0], [3, 1, 0], [3, 0, 1]], np.float32)
TI = np.array([0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3], np.uint8)
g.node(mesh=g.mesh([{'attributes': {'POSITION': g.acc(TV, 'VEC3')}, 'indices': g.acc(TI, 'SCALAR')}]))
g.save('interleaved_u8', glb=True)

# 3. sparse accessor: a few vertices pushed outwards; 4. morph target with default weights
g = G()
idx = np.array([20, 40, 60], np.uint32)
vals = (V[idx] * 1.4).astype(np.float32)
p = g.acc(V, 'VEC3', extra={'sparse': {'count': 3, 'indices': {'bufferView': g.view(idx.tobytes()), 'componentType': 5125},
                                       'values': {'bufferView': g.view(vals.tobytes())}}})
g.j['accessors'][p]['min'] = (np.minimum(V.min(0), vals.min(0))).tolist(); g.j['accessors'][p]['max'] = (np.maximum(V.max(0), vals.max(0))).tolist()
t = g.acc(UV, 'VEC2')
delta = np.zeros_like(V); delta[:, 2] = 0.6 * np.maximum(V[:, 2], 0)
dp = g.acc(delta.astype(np.float32), 'VEC3')
g.node(mesh=g.mesh([{'attributes': {'POSITION': p, 'TEXCOORD_0': t}, 'indices': g.acc(F.ravel(), 'SCALAR'), 'targets': [{'POSITION': dp}]}], weights=[0.5]))
g.save('sparse_morph')

# 5. hierarchy: TRS with rotation, a matrix child, an instance, a mirrored instance
g = G()
p = g.acc(V, 'VEC3'); t = g.acc(UV, 'VEC2'); mi = g.mesh([{'attributes': {'POSITION': p, 'TEXCOORD_0': t}, 'indices': g.acc(F.ravel(), 'SCALAR')}])
c = g.node(root=False, mesh=mi, matrix=[0.5, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 0.5, 0, 0, 0, 2.5, 1])
q = [0, np.sin(np.pi / 8), 0, np.cos(np.pi / 8)]
g.node(mesh=mi, translation=[0.3, -0.2, 0.1], rotation=q, scale=[1.0, 1.5, 0.8], children=[c])
g.node(mesh=mi, translation=[3, 0, 0], scale=[-1, 1, 1])
g.save('hierarchy')

# 6. skinned: two joints, rotated; unnormalized weights; a vertex with zero weights
g = G()
p = g.acc(V, 'VEC3'); t = g.acc(UV, 'VEC2')
J = np.zeros((len(V), 4), np.uint16); J[:, 1] = 1
W = np.zeros((len(V), 4), np.float32)
up = (V[:, 2] + 1) / 2
W[:, 0] = 1 - up; W[:, 1] = up
W[::7] *= 0.8            # do not sum to 1
W[5] = 0                 # no weights at all
ibm = np.stack([np.eye(4), np.eye(4)]).astype(np.float32)
ibm[1][:3, 3] = [0, 0, -0.5]
ibm_acc = g.acc(np.ascontiguousarray(ibm.transpose(0, 2, 1)).reshape(2, 16), 'MAT4')
g.j['accessors'][ibm_acc]['count'] = 2
j0 = g.node(root=False, translation=[0, 0, 0])
j1 = g.node(root=False, translation=[0, 0, 0.5], rotation=[np.sin(np.pi / 12), 0, 0, np.cos(np.pi / 12)])
g.j['nodes'][j0]['children'] = [j1]
g.j['skins'] = [{'joints': [j0, j1], 'inverseBindMatrices': ibm_acc}]
mesh = g.mesh([{'attributes': {'POSITION': p, 'TEXCOORD_0': t, 'JOINTS_0': g.acc(J, 'VEC4'), 'WEIGHTS_0': g.acc(W, 'VEC4')}, 'indices': g.acc(F.ravel(), 'SCALAR')}])
g.node(mesh=mesh, skin=0, translation=[5, 5, 5])
g.j['scenes'][0]['nodes'].insert(0, j0)
g.save('skinned')

# 7. non-indexed triangles, in the second scene (the default)
g = G()
tri = V[F.ravel()].astype(np.float32)
g.node(mesh=g.mesh([{'attributes': {'POSITION': g.acc(tri, 'VEC3'), 'TEXCOORD_0': g.acc(UV[F.ravel()].astype(np.float32), 'VEC2')}}]))
g.j['scenes'] = [{'nodes': []}, {'nodes': [0]}]
g.j['scene'] = 1
g.save('nonindexed_scene1')
print(out)
