"""The highway-env side of ctsdg-sim's highway-env backend (embedded in the binary and
loaded into its interpreter by src/sim/highway_env.rs).

`Sim(road_json, zone_lanes)` builds the road of a domain's `road.json` with
highway-env's road API (RoadNetwork, StraightLane, CircularLane), spawns the demand
as seeded Poisson streams, one per route, and steps the Road directly
(`road.act(); road.step(dt)`, no gym wrapper). `Sim.step()` is the one call per step:
it returns the vehicles on the zone's lanes as plain tuples, the vehicles that
crashed, and whether demand is left.

Vehicles are `Driver`s: highway-env's IDMVehicle (IDM longitudinal control, lane
tracking by its steering controller) with per-vehicle parameters from the driver
population, speed look-ahead for curved connectors, Krauss-like dawdling, and the
right of way at yield points (a yield or stop line at the start of a junction
connector: brake to the line while a foe would reach a conflict point within the
accepted gap; at a stop line, halt first). A controlled vehicle (the reactive
vehicle of the closed loop) ignores right of way and follows its target speed.
"""
import json
import math
import random

from highway_env.road.lane import CircularLane, LineType, StraightLane
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.kinematics import Vehicle

NONE = (LineType.NONE, LineType.NONE)
LENGTH = Vehicle.LENGTH
TELEPORT_S = 300.0  # a vehicle stopped this long is removed (SUMO's time-to-teleport)


def time_to_cover(d, v, a, vmax):
    """Seconds to drive d metres from speed v, accelerating at a up to vmax."""
    if d <= 0:
        return 0.0
    v = max(v, 0.0)
    if v >= vmax:
        return d / max(v, 0.1)
    d_acc = (vmax * vmax - v * v) / (2 * a)
    if d <= d_acc:
        return (-v + math.sqrt(v * v + 2 * a * d)) / a
    return (vmax - v) / a + (d - d_acc) / vmax


class Driver(IDMVehicle):
    """An IDM vehicle with its driver type's parameters and right-of-way logic."""

    def __init__(self, sim, vid, route_id, plan, position, heading, speed, drv, desired, rng):
        super().__init__(sim.road, position, heading, speed, target_lane_index=plan[0], target_speed=desired, route=list(plan))
        self.sim, self.vid, self.route_id, self.plan = sim, vid, route_id, plan
        self.plan_set = set(plan)
        self.path_code = sim.route_paths.get(route_id, -1)
        self.rng = rng
        self.desired = desired
        self.TIME_WANTED = drv["time_wanted_s"]
        self.COMFORT_ACC_MAX = drv["comfort_acc_mps2"]
        self.COMFORT_ACC_MIN = -drv["comfort_dec_mps2"]
        self.DISTANCE_WANTED = drv["min_gap_m"] + LENGTH
        self.POLITENESS = drv["politeness"]
        self.LANE_CHANGE_MAX_BRAKING_IMPOSED = drv["lc_max_braking_mps2"]
        self.enable_lane_change = False  # single-lane roads: MOBIL has no side lane
        self.dawdle = drv["dawdle"]
        self.accept_gap = drv["accept_gap_s"]
        self.impatience = drv["impatience"]
        self.stop_wait = drv["stop_wait_s"]
        self.ignore_slow_below = drv["ignore_foe_speed_mps"] if rng.random() < drv["ignore_foe_prob"] else -1.0
        self.controlled = False
        self.override = None
        self.passed = set()  # yield points behind the vehicle (committed or crossed)
        self.stop_done = False
        self.waited = 0.0
        self.still = 0.0

    def on_state_update(self):
        # The closest lane among the plan's lanes around the current one (highway-env
        # searches every lane of the network: the measured hot spot).
        if not hasattr(self, "plan"):
            return super().on_state_update()
        k = self.plan_k()
        best, best_d = self.lane_index, math.inf
        for idx in self.plan[max(k - 1, 0):k + 2]:
            d = self.sim.lanes[idx].distance_with_heading(self.position, self.heading)
            if d < best_d:
                best, best_d = idx, d
        self.lane_index = best
        self.lane = self.sim.lanes[best]

    def leader(self, k):
        """The nearest vehicle ahead along the plan (this lane and the next two), and
        its distance (centre to centre). Vehicles on a lane that merges into one of
        these lanes count once they are closer to the merge point, if they have the
        right to be there (not waiting at a yield line)."""
        lane = self.sim.lanes[self.plan[k]]
        s_me = lane.local_coordinates(self.position)[0]
        offs = {}
        ends = {}
        acc = 0.0
        for idx in self.plan[k:k + 3]:
            offs[idx] = acc
            acc += self.sim.lanes[idx].length
            ends[idx[1]] = acc
        best, best_d = None, math.inf
        for other in self.sim.road.vehicles:
            if other is self:
                continue
            oi = other.lane_index
            o = offs.get(oi)
            if o is not None:
                d = o + other.lane.local_coordinates(other.position)[0] - s_me
            else:
                end = ends.get(oi[1])
                if end is None or (oi in self.sim.yields and oi not in other.passed and not other.controlled):
                    continue
                d = end - (other.lane.length - other.lane.local_coordinates(other.position)[0]) - s_me
            if 0 <= d < best_d:
                best, best_d = other, d
        return best, best_d

    def idm(self, front, d):
        """IDM acceleration towards the target speed behind `front`, `d` metres ahead
        (centre to centre, along the plan)."""
        v0 = self.target_speed
        if self.lane is not None and self.lane.speed_limit is not None:
            v0 = min(v0, self.lane.speed_limit)
        v = max(self.speed, 0.0)
        acc = self.COMFORT_ACC_MAX * (1 - (v / max(v0, 0.1)) ** self.DELTA)
        if front is not None:
            acc -= self.COMFORT_ACC_MAX * (self.desired_gap(self, front) / max(d, 0.1)) ** 2
        return acc

    # The plan index of the lane the vehicle is steering to.
    def plan_k(self):
        try:
            return self.plan.index(self.target_lane_index)
        except ValueError:
            return 0

    def lookahead_limit(self, k):
        """Speed from which the vehicle can brake comfortably to every coming lane's limit."""
        lane = self.sim.lanes[self.plan[k]]
        rest = lane.length - lane.local_coordinates(self.position)[0]
        b = -self.COMFORT_ACC_MIN
        v = math.inf
        for idx in self.plan[k + 1:]:
            if rest > 80:
                break
            nl = self.sim.lanes[idx]
            if nl.speed_limit is not None:
                v = min(v, math.sqrt(nl.speed_limit ** 2 + 2 * b * max(rest - LENGTH / 2, 0.0)))
            rest += nl.length
        return v

    def yield_acc(self, k, dt):
        """The acceleration that respects the next yield point (inf when none binds)."""
        if k + 1 >= len(self.plan):
            return math.inf
        # The vehicle is on the approach (plan[k]) of a yield connector, or already
        # steering into it (plan[k] is the connector) but not committed.
        if self.plan[k] in self.sim.yields and self.plan[k] not in self.passed and k > 0:
            conn, app = self.plan[k], self.plan[k - 1]
        elif self.plan[k + 1] in self.sim.yields and self.plan[k + 1] not in self.passed:
            conn, app = self.plan[k + 1], self.plan[k]
        else:
            return math.inf
        yp = self.sim.yields[conn]
        alane = self.sim.lanes[app]
        d_stop = alane.length - alane.local_coordinates(self.position)[0] - LENGTH / 2
        if d_stop < -1.0:
            self.passed.add(conn)
            return math.inf
        if d_stop > 100:
            return math.inf
        v = max(self.speed, 0.0)
        if v < 0.5 and d_stop < 3.0:
            self.waited += dt
        if yp["stop"] and not self.stop_done:
            if v < 0.3 and d_stop < 1.5:
                self.still += dt
                if self.still >= self.stop_wait:
                    self.stop_done = True
            blocked = not self.stop_done
        else:
            blocked = False
        if not blocked:
            blocked = self.foe_blocked(yp, d_stop)
        if not blocked:
            if d_stop < 0.5 + v * dt:
                self.passed.add(conn)  # committed
            return math.inf
        # Too close to stop: go.
        if v * v / (2 * self.ACC_MAX) > d_stop + 0.5 and not (yp["stop"] and not self.stop_done and v < 2.0):
            self.passed.add(conn)
            return math.inf
        # IDM towards a standing obstacle at the stop line.
        gap = max(d_stop + 0.2, 0.1)
        ab = -self.COMFORT_ACC_MAX * self.COMFORT_ACC_MIN
        s_star = 0.5 + v * self.TIME_WANTED + v * v / (2 * math.sqrt(ab))
        v0 = max(self.target_speed, 0.1)
        return self.COMFORT_ACC_MAX * (1 - (v / v0) ** self.DELTA - (s_star / gap) ** 2)

    def foe_blocked(self, yp, d_stop):
        a = self.COMFORT_ACC_MAX
        gap = self.accept_gap * (1 - self.impatience * min(self.waited / 10.0, 1.0))
        for conf in yp["conflicts"]:
            d_me = d_stop + conf["at_m"]
            t_clear = time_to_cover(d_me + LENGTH + 1.0, self.speed, a, min(self.desired, yp["v_max"]))
            foes = conf["foes"]
            for other in self.sim.road.vehicles:
                if other is self:
                    continue
                f = foes.get(other.lane_index)
                if f is None or f[1] not in other.plan_set:
                    continue
                d_f = f[0] - other.lane.local_coordinates(other.position)[0] - LENGTH / 2
                if d_f < -(LENGTH + 1.0):
                    continue
                if d_f <= 0:
                    return True
                if other.speed < self.ignore_slow_below:
                    continue
                if d_f / max(other.speed, 0.1) < t_clear + gap:
                    return True
        return False

    def act(self, action=None):
        if self.crashed:
            return
        dt = self.sim.dt
        self.follow_road()
        steering = self.steering_control(self.target_lane_index)
        steering = max(-self.MAX_STEERING_ANGLE, min(self.MAX_STEERING_ANGLE, steering))
        k = self.plan_k()
        if self.controlled and self.override is not None:
            self.target_speed = self.override
        else:
            self.target_speed = min(self.desired, self.lookahead_limit(k))
        front, d = self.leader(k)
        acc = self.idm(front, d)
        if not self.controlled:
            acc = min(acc, self.yield_acc(k, dt))
        if self.dawdle > 0:
            acc -= self.dawdle * self.COMFORT_ACC_MAX * self.rng.random()
        acc = max(-self.ACC_MAX, min(self.ACC_MAX, acc))
        acc = max(acc, -self.speed / dt)  # no reversing
        Vehicle.act(self, {"steering": steering, "acceleration": acc})


class Sim:
    """One highway-env simulation of a domain's road."""

    def __init__(self, road_json, zone_lanes):
        with open(road_json) as f:
            cfg = json.load(f)
        self.dt = cfg["step_s"]
        width = cfg["lane_width_m"]
        net = RoadNetwork()
        self.by_id = {}
        for l in cfg["lanes"]:
            sh = l["shape"]
            if sh["kind"] == "straight":
                lane = StraightLane(sh["start"], sh["end"], width=width, line_types=NONE, speed_limit=l["speed_mps"])
            else:
                ccw = sh["end_rad"] > sh["start_rad"]
                lane = CircularLane(sh["center"], sh["radius_m"], sh["start_rad"], sh["end_rad"], clockwise=ccw, width=width, line_types=NONE, speed_limit=l["speed_mps"])
            net.add_lane(l["from"], l["to"], lane)
            self.by_id[l["id"]] = (l["from"], l["to"], 0)
        self.by_edge = {l["edge"]: self.by_id[l["id"]] for l in cfg["lanes"]}
        self.lanes = {idx: net.get_lane(idx) for idx in self.by_id.values()}
        self.rng = random.Random(cfg["seed"])
        import numpy as np
        self.road = Road(network=net, vehicles=[], np_random=np.random.RandomState(cfg["seed"] % (2 ** 32)), record_history=False, neighbour_vehicles_connected_lanes=False)
        self.yields = {}
        for y in cfg["yields"]:
            confs = []
            for c in y["conflicts"]:
                foes = {self.by_id[f["lane"]]: (f["offset_m"], self.by_id[f["via"]]) for f in c["foes"]}
                confs.append({"at_m": c["at_m"], "foes": foes})
            idx = self.by_id[y["lane"]]
            self.yields[idx] = {"stop": y["stop"], "conflicts": confs, "v_max": net.get_lane(idx).speed_limit}
        self.drivers = cfg["drivers"]
        self.route_paths = cfg["route_paths"]
        self.demand_end = cfg["demand_end_s"]
        self.routes = []
        for r in cfg["routes"]:
            plan = [self.by_edge[e] for e in r["edges"]]
            first = self.rng.expovariate(r["rate_per_s"]) if r["rate_per_s"] > 0 else math.inf
            self.routes.append({"id": r["id"], "plan": plan, "rate": r["rate_per_s"], "next": first, "pending": 0, "count": 0})
        self.zone = {self.by_id[z]: k for k, z in enumerate(zone_lanes)}
        self.by_vid = {}
        self.t = 0.0
        self.step_no = 0

    def spawn(self):
        for r in self.routes:
            while r["next"] <= self.t + 1e-9 and r["next"] < self.demand_end:
                r["pending"] += 1
                r["next"] += self.rng.expovariate(r["rate"])
            if r["pending"] == 0:
                continue
            idx = r["plan"][0]
            lane = self.lanes[idx]
            drv = self.drivers[self.rng.randrange(len(self.drivers))] if r["pending"] else None
            # The nearest vehicle ahead on the first lane (rear bumper gap).
            gap = math.inf
            lead_v = 0.0
            for v in self.road.vehicles:
                if v.lane_index == idx:
                    s = lane.local_coordinates(v.position)[0] - LENGTH / 2
                    if s < gap:
                        gap, lead_v = s, v.speed
            gap -= LENGTH  # our front bumper would be at LENGTH from the lane start
            if gap < drv["min_gap_m"] + 1.0:
                continue
            factor = min(2.0, max(0.2, drv["speed_factor"] + drv["speed_dev"] * self.rng.gauss(0.0, 1.0)))
            desired = factor * lane.speed_limit
            v0 = desired if gap == math.inf else min(desired, lead_v + max(gap - drv["min_gap_m"], 0.0) / max(drv["time_wanted_s"], 0.1))
            vid = "f_%s.%d" % (r["id"], r["count"])
            r["count"] += 1
            r["pending"] -= 1
            veh = Driver(self, vid, r["id"], r["plan"], lane.position(LENGTH / 2, 0), lane.heading_at(LENGTH / 2), v0, drv, desired, random.Random(self.rng.getrandbits(64)))
            self.road.vehicles.append(veh)
            self.by_vid[vid] = veh

    def advance(self):
        """One step of the road; returns the ids of vehicles that crashed."""
        self.spawn()
        self.road.act()
        self.road.step(self.dt)
        self.step_no += 1
        self.t = self.step_no * self.dt
        crashed = []
        keep = []
        for v in self.road.vehicles:
            last = self.lanes[v.plan[-1]]
            done = v.target_lane_index == v.plan[-1] and last.local_coordinates(v.position)[0] > last.length - LENGTH
            v.still_s = getattr(v, "still_s", 0.0) + self.dt if v.speed < 0.1 else 0.0
            if v.crashed:
                crashed.append(v.vid)
            if done or v.crashed or v.still_s > TELEPORT_S:
                self.by_vid.pop(v.vid, None)
            else:
                keep.append(v)
        self.road.vehicles = keep
        return crashed

    def step(self):
        """Advances one step; returns (observations, crashed ids, demand left)."""
        crashed = self.advance()
        obs = []
        for v in self.road.vehicles:
            k = self.zone.get(v.lane_index)
            if k is None:
                continue
            c, s = math.cos(v.heading), math.sin(v.heading)
            x = float(v.position[0]) + c * LENGTH / 2
            y = float(v.position[1]) + s * LENGTH / 2
            obs.append((v.vid, k, x, y, float(v.speed), float(v.heading), LENGTH, v.path_code))
        left = self.t < self.demand_end or bool(self.road.vehicles) or any(r["pending"] for r in self.routes)
        return obs, crashed, left

    def run_plain(self, steps):
        """Plain stepping of the same road and demand (no observations), for the benchmark."""
        for _ in range(steps):
            self.advance()
        return len(self.road.vehicles)

    def take_control(self, vid):
        v = self.by_vid.get(vid)
        if v is not None:
            v.controlled = True

    def set_target_speed(self, vid, speed):
        v = self.by_vid.get(vid)
        if v is not None:
            v.override = speed

    def release(self, vid):
        v = self.by_vid.get(vid)
        if v is not None:
            v.controlled = False
            v.override = None
