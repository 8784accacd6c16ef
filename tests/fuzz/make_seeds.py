#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets that need no build (tests/fuzz/corpus/<target>/).
The DDS and checkpoint seeds come from the targets themselves (FORESIGHT_FUZZ_WRITE_SEEDS=DIR,
see deploy/fuzz.sh --seeds). Usage: python3 tests/fuzz/make_seeds.py [repo root]"""
import json, os, struct, sys

root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), '..', '..')
corpus = os.path.join(root, 'tests', 'fuzz', 'corpus')


def put(target, name, data):
    d = os.path.join(corpus, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), 'wb') as f:
        f.write(data if isinstance(data, bytes) else data.encode())


# fuzz_fixture: the scene keys of the reference scenes, without their recorded steps.
scenes = [os.path.join(root, 'tests', 'data', 'highway_env_extra', f)
          for f in ('c1_rear_end_crash.json', 'c2_lane_change_crash.json', 'c4_list_order.json')]
for path in scenes:
    scene = json.load(open(path))
    for k in ('steps', 'summary', 'source'):
        scene.pop(k, None)
    scene['n_steps'] = 3
    put('fuzz_fixture', os.path.basename(path), json.dumps(scene))
put('fuzz_fixture', 'obstacle.json', json.dumps({
    'dt': 0.1, 'n_steps': 2, 'lanes': 2, 'initial': [
        {'x': 0, 'y': 0, 'speed': 20, 'lane': ['0', '1', 0]},
        {'x': 30, 'y': 4, 'speed': 25, 'heading': 0.01, 'target_speed': 30, 'timer': 0.5, 'delta': 4,
         'enable_lane_change': True}],
    'obstacles': [{'x': 80, 'y': 0}]}))

# fuzz_config: the shipped fleet configs and the predictor's GP config.
for rel in ('deploy/config/local.json', 'tests/data/fleet_test.json', 'predictor/config/look_ahead_gp.json'):
    put('fuzz_config', os.path.basename(rel), open(os.path.join(root, rel)).read())
put('fuzz_config', 'approaches.json', json.dumps({'approach': 'conv3d-a2c', 'scenario': 'merge',
                                                   'observation': {'preset': 'fast'}, 'eval': {'episodes': 2}}))
put('fuzz_config', 'predictor.json', json.dumps({'gp': {}, 'fit': {}, 'history': 30}))

# fuzz_track_csv: byte 0 picks the horizon (0.01, 2, 60, 3600 s), then the CSV.
rows = ''.join('%g,%g,%g,%g,%g\n' % (0.1 * i, 2.0 * i, 0.1, 20 + 0.1 * i, 0.01 * i) for i in range(8))
put('fuzz_track_csv', 'uniform', b'\x01' + ('t,x,y,v,psi\n' + rows).encode())
put('fuzz_track_csv', 'blank-lines', b'\x02' + ('\nt,x,y,v,psi\n\n0,0,0,1,0\n0.5,0.5,0,1,0\n1,1,0,1,0.1\n').encode())
put('fuzz_track_csv', 'long-horizon', b'\x03' + ('t,x,y,v,psi\n0,0,0,30,0\n0.04,1.2,0,30,0\n0.08,2.4,0,30,0\n').encode())

# fuzz_npy: the three dtypes as write_npy writes them.
def npy(dtype, shape, payload):
    dims = ', '.join(str(d) for d in shape) + (',' if len(shape) == 1 else '')
    header = "{'descr': '%s', 'fortran_order': False, 'shape': (%s), }" % (dtype, dims)
    header += ' ' * ((64 - (10 + len(header) + 1) % 64) % 64) + '\n'
    return b'\x93NUMPY\x01\x00' + struct.pack('<H', len(header)) + header.encode() + payload
put('fuzz_npy', 'u1', npy('|u1', (2, 3), bytes(range(6))))
put('fuzz_npy', 'f4', npy('<f4', (3,), struct.pack('<3f', 1.0, -2.5, 3.0)))
put('fuzz_npy', 'f8', npy('<f8', (1, 2, 1), struct.pack('<2d', 0.5, 1e300)))

# fuzz_chunks: raw records and round trips.
def chunk(version, i, n, total, checksum, payload):
    return struct.pack('<qIIQQH', version, i, n, total, checksum, len(payload)) + payload
put('fuzz_chunks', 'raw', b'\x00' + chunk(1, 0, 2, 8, 0, b'abcd') + chunk(1, 1, 2, 8, 0, b'efgh') +
    chunk(0, 0, 1, 4, 0, b'late') + chunk(2, 3, 2, 8, 0, b'') + chunk(3, 0, 9, 4, 1, b'x'))
put('fuzz_chunks', 'round-trip', b'\x01' + struct.pack('<HB', 7, 3) + bytes(range(100)))
put('fuzz_chunks', 'round-trip-empty', b'\x01' + struct.pack('<HB', 0, 1))

# fuzz_weights: byte 0 = network (bit 0: HPN), raw (bit 1), recompute the checksum (bit 2);
# patched inputs are records {u32 offset, u8 n, n bytes} (n = 255: truncate at offset).
put('fuzz_weights', 'vfn-valid', b'\x04')
put('fuzz_weights', 'hpn-valid', b'\x05')
put('fuzz_weights', 'vfn-nan', b'\x04' + struct.pack('<IB', 200, 4) + struct.pack('<f', float('nan')))
put('fuzz_weights', 'hpn-rank', b'\x05' + struct.pack('<IB', 24, 4) + struct.pack('<I', 9))
put('fuzz_weights', 'vfn-truncated', b'\x00' + struct.pack('<IB', 100, 255))
body = struct.pack('<IIqI', 0x42575346, 2, 5, 1) + struct.pack('<I', 2) + b'fc' + struct.pack('<Iq', 1, 2) + \
    struct.pack('<2f', 1.0, 2.0)
put('fuzz_weights', 'raw-small', b'\x06' + body)
