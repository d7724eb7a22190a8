#!/usr/bin/env python3
"""Per-step cost of reading the bench-sim crossing's zone in libsumo, by reader, measured
in ONE simulation so that every reader sees the same machine load: the steps are cut
into blocks, and block k reads with reader k mod n (reading does not change the
simulation). Each step's thread CPU time (step + read) is summed per reader.

Readers: `floor` (step only, nothing read), `getters` (what the SUMO adapter does: per
lane its vehicle ids, per vehicle in range lane position, position and speed),
`ctx` (one junction context subscription of radius 150 m with lane, lane position,
position and speed, filtered here), `lanesub` (lane subscriptions of the vehicle-id
lists, then the per-vehicle getters). The zone is the 19 lanes of the bench-sim.toml
crossing (`scenarios/bench-sim.toml`, conflict node `c`), listed by hand with
approximate ranges: 131 m upstream of the conflict point, about 30 m past it.

Usage (the run directory of a `perf sim` or `simulate --preset bench` run, with
`.venv/bin/python`):
    sim_read_cost.py RUN/sim.sumocfg STEPS BLOCK floor,getters,ctx,lanesub
With BLOCK = STEPS and one reader, e.g. `floor`, it is libsumo stepping alone, to set
against plain `sumo -c RUN/sim.sumocfg` started at the same moment.
"""
import sys, time, os
sys.path.insert(0, sys.prefix + '/lib/python%d.%d/site-packages' % sys.version_info[:2])
import libsumo as V
import libsumo._libsumo as r
cfg = sys.argv[1]; steps = int(sys.argv[2]); block = int(sys.argv[3]); modes = sys.argv[4].split(',')
R = 150.0
INF = float('inf')
lanes = [(f's_in_{i}', 2361.0, INF) for i in range(3)] + [(f'w_in_{i}', 2361.0, INF) for i in range(3)]
lanes += [(l, 0.0, INF) for l in [':c_10_0', ':c_11_0', ':c_11_1', ':c_11_2', ':c_16_0', ':c_16_1', ':c_16_2']]
lanes += [(f'n_out_{i}', 0.0, 8.4) for i in range(3)] + [(f'e_out_{i}', 0.0, 30.0) for i in range(3)]
lane_ix = {l[0]: i for i, l in enumerate(lanes)}
V.start(['sumo', '-c', cfg, '--no-step-log', 'true', '--no-warnings', 'true', '--duration-log.disable', 'true'])
step = r.simulation_step
lv, pos, spd, lpos = r.lane_getLastStepVehicleIDs, r.vehicle_getPosition, r.vehicle_getSpeed, r.vehicle_getLanePosition
VARS = [V.VAR_LANE_ID, V.VAR_LANEPOSITION, V.VAR_POSITION, V.VAR_SPEED]
cpu = {m: 0.0 for m in modes}; n = {m: 0 for m in modes}; nread = {m: 0 for m in modes}; nret = {m: 0 for m in modes}
def on(m):
    if m == 'ctx': r.junction_subscribeContext('c', V.CMD_GET_VEHICLE_VARIABLE, R, VARS)
    if m == 'lanesub':
        for l, _, _ in lanes: r.lane_subscribe(l, [V.LAST_STEP_VEHICLE_ID_LIST])
def off(m):
    if m == 'ctx': r.junction_unsubscribeContext('c', V.CMD_GET_VEHICLE_VARIABLE, R)
    if m == 'lanesub':
        for l, _, _ in lanes: r.lane_subscribe(l, [])
def read_lanes(ids_of, out):
    for i, (l, mn, mx) in enumerate(lanes):
        ids = ids_of(l)
        for vid in reversed(ids):
            if mn > 0 or mx < INF:
                p = lpos(vid)
                if p < mn: break
                if p > mx: continue
            out.append((vid, i, pos(vid), spd(vid)))
k = 0; b = 0
while k < steps:
    m = modes[b % len(modes)]; b += 1
    on(m)
    for _ in range(block):
        if k >= steps: break
        a = time.thread_time()
        step(0.0)
        out = []
        if m == 'getters':
            read_lanes(lv, out)
        elif m == 'lanesub':
            res = r.lane_getAllSubscriptionResults()
            read_lanes(lambda l: res[l][V.LAST_STEP_VEHICLE_ID_LIST], out)
        elif m == 'ctx':
            res = r.junction_getContextSubscriptionResults('c')
            nret[m] += len(res)
            for vid, d in res.items():
                i = lane_ix.get(d[V.VAR_LANE_ID])
                if i is None: continue
                mn, mx = lanes[i][1], lanes[i][2]
                p = d[V.VAR_LANEPOSITION]
                if p < mn or p > mx: continue
                out.append((vid, i, d[V.VAR_POSITION], d[V.VAR_SPEED]))
        cpu[m] += time.thread_time() - a; n[m] += 1; nread[m] += len(out)
        k += 1
    off(m)
V.close()
base = cpu.get('floor')
for m in modes:
    per = cpu[m] / max(n[m], 1) * 1e3
    rel = f'  {cpu[m]/n[m]/(base/n["floor"]):.3f}x floor' if base else ''
    print(f'{m:8s} {n[m]} steps  {per:.3f} ms/step (step + read){rel}  read {nread[m]/max(n[m],1):.1f} veh/step  ctx returned {nret[m]/max(n[m],1):.1f}/step', flush=True)
print('load', os.getloadavg())
