#!/usr/bin/env python3
"""Session-17 experiment: a checkpoint whose online (and target) weights are the element-wise mean
of several checkpoints' online weights (stochastic weight averaging of a run's last checkpoints).
Usage: avg.py OUT CKPT... (OUT is built from a copy of the second CKPT, a lean snapshot)."""
import json, os, shutil, struct, sys
from array import array

def read_st(path):
    b = open(path, 'rb').read()
    n = struct.unpack('<Q', b[:8])[0]
    header = b[8:8 + n]
    data = array('f'); data.frombytes(b[8 + n:])
    return b[:8 + n], data

def checksum(b):
    M = (1 << 64) - 1
    h = (0xcbf29ce484222325 ^ len(b)) & M
    n8 = len(b) // 8
    words = array('Q'); words.frombytes(b[:n8 * 8])
    for w in words:
        h = ((h ^ w) * 0x100000001b3) & M
        h = ((h << 29) | (h >> 35)) & M
    for c in b[n8 * 8:]:
        h = ((h ^ c) * 0x100000001b3) & M
    return h

out, ckpts = sys.argv[1], sys.argv[2:]
if os.path.exists(out): shutil.rmtree(out)
shutil.copytree(ckpts[1], out)
head, acc = read_st(os.path.join(ckpts[0], 'agent/learner/online.safetensors'))
for c in ckpts[1:]:
    h2, d = read_st(os.path.join(c, 'agent/learner/online.safetensors'))
    assert h2 == head, c
    for i in range(len(acc)): acc[i] += d[i]
k = float(len(ckpts))
for i in range(len(acc)): acc[i] /= k
blob = head + acc.tobytes()
for f in ('online', 'target'):
    open(os.path.join(out, f'agent/learner/{f}.safetensors'), 'wb').write(blob)
m = json.load(open(os.path.join(out, 'manifest.json')))
for f in m['files']:
    b = open(os.path.join(out, f), 'rb').read()
    m['files'][f] = {'bytes': len(b), 'checksum': '%016x' % checksum(b)}
json.dump(m, open(os.path.join(out, 'manifest.json'), 'w'), indent=2)
