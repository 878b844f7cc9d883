"""The GCS 2 client and PiGcsHexapod driver (pipython through its socket gateway) against
the loopback C-887 emulator."""
import numpy as np
import pytest

pytest.importorskip("pipython")

from diagrams.emulators import gcs as emu_gcs  # noqa: E402
from models import hexapod as hx  # noqa: E402
from systems.hardware.gcs import GcsHexapodClient, HardwareError  # noqa: E402
from systems.hardware.hexapod import STATUS_FAULT, PiGcsHexapod  # noqa: E402
from systems.hexapod import STATUS_MOVING, STATUS_ON_TARGET, STATUS_REFUSED  # noqa: E402
from tests.hardware_helpers import paced, wait_for  # noqa: E402

MODEL = hx.HexapodModel()
V = 5e-3  # m/s: a quick ramp keeps the test short


@pytest.fixture
def emulator():
    with emu_gcs.GcsEmulator() as emu:
        yield emu


@pytest.fixture(params=[True, False], ids=["pipelined", "pipython"])
def pipelined(request):
    """Both poll paths of GcsHexapodClient: one exchange per poll, and pipython's queries."""
    return request.param


def _run(emu, command, velocity=V, **kw):
    client = GcsHexapodClient("127.0.0.1", emu.port, **kw)
    drv = PiGcsHexapod(client, MODEL, velocity_m_per_s=velocity)
    sim, ctx = paced(drv, [(0, np.asarray(command, dtype=float))])
    return client, drv, sim, ctx


def test_identity_referencing_and_a_ramp_at_vls(emulator, pipelined):
    target = [0.0, 1e-3, 0.0, 0.0, 0.0, 0.0]
    client, drv, sim, ctx = _run(emulator, target, pipelined=pipelined)
    try:
        assert "C-887" in client.identity and client.all_referenced
        assert wait_for(lambda: "VLS 5" in emulator.received)  # mm/s on the wire
        sim.AdvanceTo(0.08)
        y_mid = drv.get_output_port(0).Eval(ctx)[1]
        assert 0.0 < y_mid < 1e-3  # on its way at 5 mm/s: 1 mm takes 0.2 s
        assert drv.get_output_port(2).Eval(ctx)[0] == STATUS_MOVING
        sim.AdvanceTo(0.4)
        pose = drv.get_output_port(0).Eval(ctx)
        np.testing.assert_allclose(pose, target, atol=1e-9)  # the emulator prints 7 decimals of mm
        assert drv.get_output_port(2).Eval(ctx)[0] == STATUS_ON_TARGET
        # the leg lengths are models/hexapod.py's inverse kinematics of the measured pose
        np.testing.assert_allclose(drv.get_output_port(1).Eval(ctx), hx.leg_lengths(MODEL, pose), rtol=0, atol=1e-12)
        assert any(line.startswith("MOV X 0") and "Y 1" in line for line in emulator.received)
        assert drv.report()["polls"] > 10
    finally:
        client.close()


def test_unreachable_commands_are_refused_locally_and_by_the_controller(emulator, pipelined):
    client, drv, sim, ctx = _run(emulator, [0.0, 0.1, 0.0, 0.0, 0.0, 0.0], pipelined=pipelined)  # 100 mm: outside ±22.5 mm
    try:
        sim.AdvanceTo(0.05)
        assert drv.get_output_port(2).Eval(ctx)[0] == STATUS_REFUSED
        assert not any(line.startswith("MOV") for line in emulator.received)  # never sent
    finally:
        client.close()
    # a controller whose travel is narrower than the model's refuses with error 7
    emulator.travel = np.full(6, 0.5)
    client, drv, sim, ctx = _run(emulator, [0.0, 1e-3, 0.0, 0.0, 0.0, 0.0], pipelined=pipelined)
    try:
        sim.AdvanceTo(0.1)
        assert drv.get_output_port(2).Eval(ctx)[0] == STATUS_REFUSED
        assert client.latest().error == emu_gcs.E_OUT_OF_LIMITS
        np.testing.assert_allclose(drv.get_output_port(0).Eval(ctx), 0.0, atol=1e-12)  # did not move
    finally:
        client.close()


def test_a_controller_error_is_a_fault(emulator, pipelined):
    client, drv, sim, ctx = _run(emulator, np.zeros(6), pipelined=pipelined)
    try:
        sim.AdvanceTo(0.05)
        assert drv.get_output_port(2).Eval(ctx)[0] == STATUS_ON_TARGET
        emulator.set_error(1000)  # a controller-internal error (any code but 0 and 7)
        sim.AdvanceTo(0.15)
        assert drv.get_output_port(2).Eval(ctx)[0] == STATUS_FAULT
        assert "1000" in drv.fault
    finally:
        client.close()


def test_disconnect_mid_run_is_a_fault_with_the_pose_held(emulator, pipelined):
    client, drv, sim, ctx = _run(emulator, [0.0, 1e-3, 0.0, 0.0, 0.0, 0.0], pipelined=pipelined)
    try:
        sim.AdvanceTo(0.06)
        emulator.disconnect()
        assert wait_for(lambda: not client.latest().connected, 2.0)
        sim.AdvanceTo(0.1)
        assert drv.get_output_port(2).Eval(ctx)[0] == STATUS_FAULT
        held = drv.get_output_port(0).Eval(ctx).copy()
        sim.AdvanceTo(0.15)
        np.testing.assert_array_equal(drv.get_output_port(0).Eval(ctx), held)
        assert drv.fault
    finally:
        client.close()


def test_a_pipelined_poll_asks_err_every_10_ms_and_once_after_each_mov(emulator):
    # 5 ms poll (A157): ERR? on every 2nd poll (A90: ~10 ms) and right after the one MOV
    # of a constant command (on an odd poll that is one more)
    client, drv, sim, ctx = _run(emulator, [0.0, 1e-4, 0.0, 0.0, 0.0, 0.0], poll_period_s=5e-3)
    try:
        sim.AdvanceTo(0.1)
    finally:
        client.close()
    polls = client.latest().polls
    words = [line.split()[0] for line in emulator.received if line.split()]
    lines = words[words.index("VLS") + 1:]  # the polling thread's, after the connection's
    assert polls >= 5
    assert lines.count("MOV") == 1 and lines[lines.index("MOV") + 1] == "ERR?"
    assert lines.count("POS?") == polls and lines.count("ONT?") == polls
    assert lines.count("ERR?") - (polls + 1) // 2 in (0, 1)
    np.testing.assert_allclose(client.latest().pose[1], 1e-4, atol=1e-9)  # 0.1 mm at 5 mm/s: 20 ms


def test_safe_stop_halts_and_ignores_later_commands(emulator):
    client, drv, sim, ctx = _run(emulator, [0.0, 1e-3, 0.0, 0.0, 0.0, 0.0])
    try:
        sim.AdvanceTo(0.06)
        assert drv.safe_stop()
        assert wait_for(lambda: any(line.strip() == "HLT" for line in emulator.received))
        y_stop = emulator.positions()[1]
        sim.AdvanceTo(0.2)
        assert 0.0 < y_stop < 1.0  # mm: stopped part-way
        np.testing.assert_allclose(emulator.positions()[1], y_stop, atol=1e-9)
        assert drv.get_output_port(2).Eval(ctx)[0] == STATUS_FAULT  # error 10 after HLT
    finally:
        client.close()


def test_an_unreferenced_controller_is_refused():
    with emu_gcs.GcsEmulator(referenced=False) as emu:
        client = GcsHexapodClient("127.0.0.1", emu.port)
        try:
            drv = PiGcsHexapod(client, MODEL)
            with pytest.raises(HardwareError, match="not referenced"):
                drv.start()
        finally:
            client.close()


def test_nobody_listening_is_one_clear_error():
    emu = emu_gcs.GcsEmulator()
    port = emu.port
    emu.close()
    with pytest.raises(HardwareError, match=f"cannot connect to 127.0.0.1:{port}"):
        GcsHexapodClient("127.0.0.1", port)
