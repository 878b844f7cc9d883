"""The supervisor's whole process against a kinematic stand-in of the cell (plain
Python, fast): a hexapod moving at the feed rate toward its command, a grinding contact
F = k * depth while feeding (through a 50 ms lag, the compliant loop), material removed
by the tool circle. It
checks the flow of states of both processes (§9, §10.1) on a wall (Figure 9.3)."""
import math

import numpy as np
import pytest

from models.supervisor_logic import ProcessPlan, SupervisorLogic

R = 2e-3
RPM = 2 * math.pi / 60


class FakeCell:
    """Tool bottom (y, z) = pose (offset 0); surface z = h(y) + piezo."""

    def __init__(self, y, h, pose0, v=0.2e-3, dt=2e-3, k=20e3, tau=0.05):
        self.y, self.h = y, h.copy()
        self.pose = np.array(pose0, float)
        self.v, self.dt, self.k = v, dt, k
        self.a = dt / (tau + dt)  # first-order lag: the compliant structural loop
        self.piezo = 0.0
        self.f = 0.0

    def step(self, cmd, piezo_cmd):
        d = np.asarray(cmd, float) - self.pose
        dist = np.linalg.norm(d[:3])
        move = d if dist <= self.v * self.dt else d * (self.v * self.dt / dist)
        self.pose = self.pose + move
        self.piezo = piezo_cmd
        yc, zc = self.pose[1], self.pose[2] - self.piezo
        near = np.abs(self.y - yc) < R
        circle = zc + R - np.sqrt(R * R - (self.y[near] - yc) ** 2)
        # engaged depth as models/surface.py: over the cells in contact within 8 um
        hh = self.h[near]
        inside = hh > circle - 8e-6
        depth = float(hh[inside].max() - circle[inside].min()) if inside.any() else 0.0
        feeding = abs(move[1]) > 1e-12
        self.f += self.a * ((self.k * depth if feeding else 0.0) - self.f)
        self.h[near] = np.minimum(self.h[near], circle)
        return self.f


def run(process, wall=0.6e-3, t_max=3000.0):
    # the wall beyond the tool's reach from P_start (the start touch is on the base)
    y = np.arange(0, 4e-3 + 1e-9, 10e-6)
    h = np.where(y < 2.8e-3, 0.0, wall)
    pose0 = np.zeros(6)
    pose0[1], pose0[2] = 0.5e-3, 0.3e-3
    plan = ProcessPlan(y_start=0.5e-3, y_end=4e-3, process=process, travel_clearance=0.8e-3,
                       piezo_work=0.0, limit_scale=1.1)
    dt = 2e-3
    lg = SupervisorLogic(plan, dt)
    m = lg.initial(pose0)
    cell = FakeCell(y, h, pose0, dt=dt)
    ring = [0.0] * lg.rule.n
    t, k, peak_ratio = 0.0, 0, 0.0
    while t < t_max and m.state not in ("DONE", "SAFE_STOP"):
        f = cell.step(m.out, m.piezo)  # the paced command (Memory.out)
        m = lg.step(m, t, cell.pose, 0.0, 0.0, [f, 0.0], plan.spindle_speed, 0.0, cell.piezo,
                    ring[k % lg.rule.n])
        ring[k % lg.rule.n] = f
        if m.state in ("SEARCH", "GRIND", "CLEANING"):
            peak_ratio = max(peak_ratio, f / plan.limit(m.pass_depth))
        t += dt
        k += 1
    return m, cell, t, peak_ratio


@pytest.mark.parametrize("process", ["layers", "zigzag"])
def test_both_processes_flatten_a_wall(process):
    m, cell, t, ratio = run(process)
    assert m.state == "DONE", m.reason
    names = [s for _, s in m.history]
    assert names[:5] == ["PREPARE", "SPIN_UP", "TOUCH_START", "TRAVEL", "TOUCH_END"]
    # the search climbed the wall in 150 um ramp steps, one per excessive force
    z = np.array([e.z for e in m.events])
    assert len(z) >= 2 and np.allclose(np.diff(z), 150e-6) and m.peak == pytest.approx(
        len(z) * 150e-6)
    if process == "layers":
        assert "BACKWARD" in names[5:] and "TURN" not in names
    else:
        assert "TURN" in names and names.count("BACKWARD") == 1  # only before the search
    # the last pass is the cleaning pass at the target level (in the air here if the
    # rigid stand-in left nothing), then the retract
    assert m.used[-1][2] == "cleaning" and m.used[-1][1] == pytest.approx(m.z_target)
    assert names[-2:] == ["RETRACT", "DONE"]
    # the surface is down to the target line (rigid stand-in: no deflection left)
    assert cell.h.max() <= m.z_target + 1e-6
    assert ratio <= 1.0  # force never above the limit
    assert m.collisions <= len(m.events) + 4  # each ended in a retract, none stopped the run


def test_zigzag_is_faster_on_a_wall_over_the_whole_length():
    """§10.1: zigzag saves the backward motions where material spans the whole length."""
    ml, _, tl, _ = run("layers", wall=0.3e-3)
    mz, _, tz, _ = run("zigzag", wall=0.3e-3)
    assert ml.state == mz.state == "DONE"
    assert (mz.t_process_end - mz.t_process_start) < (ml.t_process_end - ml.t_process_start)
