"""The vehicle boundary over MAVLink (``run.mavlink_link``, ``run.vehicle_process``): the messages' frames and
normalisation, their checks by name, and the software's end against a peer on loopback."""

import socket
import time
import types

import numpy as np
import pytest

from conftest import SCENARIOS
from fwemu_drake.layouts import (
    ACTUATOR_CONTROLS_USED,
    ANGULAR_VELOCITY,
    COMMAND_SIZE,
    GIMBAL_ANGLES,
    MULTICOPTER_STATE_SIZE,
    POSITION,
    QUATERNION,
    VELOCITY,
)
from fwemu_drake.models.frames import gimbal_frd_rotation
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.run.mavlink_link import (
    REJECTIONS,
    CommandScale,
    MavlinkVehicleLink,
    command_through_the_wire,
    common,
    connect,
    gimbal_status_quaternion,
    mavlink_address,
    odometry_fields,
    state_from_wire,
    state_through_the_wire,
    wire_problem,
)
from fwemu_drake.run.vehicle_process import VehicleOptions, _VehicleRun, failsafe_command
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.strict_yaml import ParameterError

SERVED = ["controller: {rate_hz: 250.0, latency_s: 0.004}", "duration_s: 2.0"]


@pytest.fixture(scope="module")
def resolved():
    return resolve(load_scenario(SCENARIOS / "loop.yaml", overrides=SERVED))


def _random_state(rng) -> np.ndarray:
    x = np.zeros(MULTICOPTER_STATE_SIZE)
    x[POSITION] = rng.uniform(-300, 300, 3)
    q = rng.normal(size=4)
    x[QUATERNION] = q / np.linalg.norm(q)
    x[VELOCITY] = rng.uniform(-30, 30, 3)
    x[ANGULAR_VELOCITY] = rng.uniform(-3, 3, 3)
    x[GIMBAL_ANGLES] = [rng.uniform(-1.2, 1.2), rng.uniform(-2.0, 0.5)]
    return x


def _fields_as_received(x: np.ndarray) -> tuple:
    f = odometry_fields(x)
    return ((f["x"], f["y"], f["z"]), f["q"], (f["vx"], f["vy"], f["vz"]), True,
            (f["rollspeed"], f["pitchspeed"], f["yawspeed"]), gimbal_status_quaternion(x))


def test_the_wire_form_of_a_state_converts_back_to_it_exactly():
    """NED/FRD on the wire and W/FLU inside are converted in one place; in double precision the round trip is
    the identity to 1e-12 (the quaternion up to its sign), with the velocity in the body's FRD axes or in NED."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = _random_state(rng)
        back = state_from_wire(*_fields_as_received(x))
        sign = np.sign(back[QUATERNION] @ x[QUATERNION])
        np.testing.assert_allclose(back[QUATERNION] * sign, x[QUATERNION], atol=1e-12)
        keep = np.ones(MULTICOPTER_STATE_SIZE, bool)
        keep[QUATERNION] = False
        np.testing.assert_allclose(back[keep], x[keep], atol=1e-10)
        position, q, _, _, rates, gimbal_q = _fields_as_received(x)
        ned_velocity = [x[VELOCITY][1], x[VELOCITY][0], -x[VELOCITY][2]]
        np.testing.assert_allclose(state_from_wire(position, q, ned_velocity, False, rates, gimbal_q)[VELOCITY],
                                   x[VELOCITY], atol=1e-12)


def test_the_wires_frames_are_ned_and_frd():
    """A multicopter 10 m north-east-up of the origin, flying north, yawed to face north and pitched up: NED
    position (10, 10, −10), body-FRD velocity forward; the gimbal pitched down 30° reads pitch −30° in FRD."""
    x = np.zeros(MULTICOPTER_STATE_SIZE)
    x[POSITION] = [10.0, 10.0, 10.0]  # W = ENU
    yaw = np.pi / 2  # facing +y, north
    x[QUATERNION] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    x[VELOCITY] = [0.0, 5.0, 0.0]
    x[GIMBAL_ANGLES] = [0.0, np.radians(30.0)]  # the project's pitch: positive down (Ry(θ) in FLU)
    f = odometry_fields(x)
    np.testing.assert_allclose([f["x"], f["y"], f["z"]], [10.0, 10.0, -10.0])
    np.testing.assert_allclose([f["vx"], f["vy"], f["vz"]], [5.0, 0.0, 0.0], atol=1e-12)
    R = rotation_matrix_from_quaternion(np.asarray(f["q"]))  # FRD → NED: forward is north
    np.testing.assert_allclose(R[:, 0], [1.0, 0.0, 0.0], atol=1e-12)
    camera = rotation_matrix_from_quaternion(np.asarray(gimbal_status_quaternion(x)))
    np.testing.assert_allclose(camera, gimbal_frd_rotation(0.0, np.radians(30.0)), atol=1e-12)
    assert np.dot(camera @ [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]) > 0.0  # its forward axis points down (FRD z) at +30°


def test_through_the_wire_a_state_and_a_command_lose_only_single_precision():
    """The wire's fields are single precision: a state comes back within 2⁻²³ of each field's size (positions
    within 4e-5 m at 300 m), a command within 2⁻²³ of the rotors' full scale."""
    rng = np.random.default_rng(4)
    scale = CommandScale.of_vehicle(resolve(load_scenario(SCENARIOS / "loop.yaml")).multicopter)
    for _ in range(20):
        x = _random_state(rng)
        back = state_through_the_wire(x)
        assert np.abs(back[POSITION] - x[POSITION]).max() <= 2.0 ** -23 * 512
        assert np.abs(back[VELOCITY] - x[VELOCITY]).max() <= 1e-5
        command = np.concatenate([[rng.uniform(50, 400)], rng.uniform(-10, 10, 3), rng.uniform(-1, 1, 2)])
        wired = command_through_the_wire(command, scale)
        assert abs(wired[0] - command[0]) <= 2.0 ** -23 * scale.thrust_N
        assert np.abs(wired[1:4] - command[1:4]).max() <= 2.0 ** -23 * scale.torque_N_m.max()
        np.testing.assert_allclose(wired[4:], command[4:], rtol=1e-6)


def test_the_commands_are_normalised_by_the_rotors_and_clipped_to_the_message():
    """The Alta X (4 rotors of 122 N at 0.68 m, 45° X, k_Q/k_T 0.05 m): thrust 488 N full scale; roll and pitch
    torque 2 · 122 · 0.68 sin 45° = 117.3 N·m; yaw 2 · 122 · 0.05 = 12.2 N·m. A command beyond them is clipped
    to the message's range and flagged."""
    scale = CommandScale.of_vehicle(resolve(load_scenario(SCENARIOS / "loop.yaml")).multicopter)
    assert scale.thrust_N == pytest.approx(488.0)
    np.testing.assert_allclose(scale.torque_N_m, [2 * 122 * 0.68 * np.sin(np.pi / 4)] * 2 + [12.2], rtol=1e-12)
    command = np.array([244.0, 11.73, -5.0, 1.22, 0.0, 0.0])
    controls, clipped = scale.controls(command)
    np.testing.assert_allclose(controls[ACTUATOR_CONTROLS_USED], [0.1, 5.0 / 117.3, -0.1, 0.5], rtol=1e-3)  # FRD
    assert not clipped
    controls, clipped = scale.controls(np.array([600.0, 200.0, 0.0, -20.0, 0.0, 0.0]))
    assert clipped and controls[ACTUATOR_CONTROLS_USED] == [1.0, -0.0, 1.0, 1.0]


def test_bad_states_on_the_wire_are_named():
    """Non-finite fields, a position, velocity or rate beyond the bounds, a quaternion far from unit norm and a
    gimbal at its lock are refused, each by its name."""
    x = _random_state(np.random.default_rng(5))
    good = _fields_as_received(x)
    assert wire_problem([*good[0], *good[1]], state_from_wire(*good)) is None
    assert wire_problem([np.nan, 0.0]) == "non_finite"
    far = x.copy()
    far[POSITION] = [2e5, 0.0, 0.0]
    assert wire_problem([0.0], far) == "out_of_range"
    locked = x.copy()
    locked[GIMBAL_ANGLES] = [1.58, 0.0]
    assert wire_problem([0.0], locked) == "out_of_range"
    unnormal = x.copy()
    unnormal[QUATERNION] *= 1.01
    assert wire_problem([0.0], unnormal) == "out_of_range"


def test_a_malformed_address_is_refused_by_its_argument():
    assert mavlink_address("udpin:127.0.0.1:14560") == ("udpin", "127.0.0.1", 14560)
    for bad in ("tcp:127.0.0.1:5760", "udpin:127.0.0.1", "udpout::14560", "udpin:127.0.0.1:0", "udpin:h:x"):
        with pytest.raises(ParameterError, match="argument --mavlink"):
            mavlink_address(bad)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _send_state(peer, stamp_us: int, x: np.ndarray, *, frame: int = common.MAV_FRAME_LOCAL_NED, gimbal=True,
                corrupt: dict | None = None) -> None:
    if gimbal:
        peer.mav.gimbal_device_attitude_status_send(0, 0, stamp_us // 1000, 32, gimbal_status_quaternion(x), 0.0,
                                                    0.0, 0.0, 0, 0.0, 0.0, 0)
    f = {**odometry_fields(x), **(corrupt or {})}
    nan = float("nan")
    peer.mav.odometry_send(stamp_us, frame, common.MAV_FRAME_BODY_FRD, f["x"], f["y"], f["z"], f["q"], f["vx"],
                           f["vy"], f["vz"], f["rollspeed"], f["pitchspeed"], f["yawspeed"], [nan] * 21,
                           [nan] * 21, 0, common.MAV_ESTIMATOR_TYPE_NAIVE, 100)


def _drain(link, seconds: float = 0.3) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        link.state_at_or_before(10.0, 10.0)
        time.sleep(0.01)


def _peer_and_link(resolved):
    """A vehicle's end on loopback (pymavlink, listening) and the software's, which has told it where it is."""
    port = _free_port()
    peer = connect(f"udpin:127.0.0.1:{port}", common.MAV_COMP_ID_AUTOPILOT1)
    link = MavlinkVehicleLink(resolved, f"udpout:127.0.0.1:{port}")
    link.heartbeat.tick(common.MAV_STATE_STANDBY)
    deadline = time.monotonic() + 5.0
    while peer.recv_msg() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    return peer, link


def test_the_softwares_end_takes_a_state_from_attitude_quaternion_and_local_position_ned(resolved):
    """The two-message form: the attitude, then the position of the same time_boot_ms, NED velocity; the state is
    the one sent, within single precision."""
    peer, link = _peer_and_link(resolved)
    try:
        x = _random_state(np.random.default_rng(6))
        f = odometry_fields(x)
        ned_velocity = [x[VELOCITY][1], x[VELOCITY][0], -x[VELOCITY][2]]
        peer.mav.gimbal_device_attitude_status_send(0, 0, 12, 32, gimbal_status_quaternion(x), 0.0, 0.0, 0.0, 0,
                                                    0.0, 0.0, 0)
        peer.mav.attitude_quaternion_send(12, *f["q"], f["rollspeed"], f["pitchspeed"], f["yawspeed"], [0.0] * 4)
        peer.mav.local_position_ned_send(12, f["x"], f["y"], f["z"], *ned_velocity)
        _drain(link)
        stamp, state = link.state_at_or_before(1.0, 1.0)
        assert stamp == pytest.approx(0.012) and not link.rejected
        np.testing.assert_allclose(state, state_through_the_wire(x), atol=1e-5)
    finally:
        link.close()
        peer.close()


def test_the_softwares_end_takes_good_states_and_counts_the_bad_ones_by_name(resolved):
    """A peer on loopback sends a good state, then one each: non-finite, out of range, in a wrong frame, without
    its gimbal's status, and older than the newest: only the good states are used, and each refusal is counted
    under its name. The software's command arrives as SET_ACTUATOR_CONTROL_TARGET and GIMBAL_DEVICE_SET_ATTITUDE,
    normalised and in FRD."""
    peer, link = _peer_and_link(resolved)
    try:
        x = resolved.start.multicopter
        _send_state(peer, 4000, x)
        _send_state(peer, 8000, x, corrupt={"vx": float("nan")})
        _send_state(peer, 12000, x, corrupt={"x": 3e5})
        _send_state(peer, 16000, x, frame=common.MAV_FRAME_BODY_FRD)
        _send_state(peer, 20000, x, gimbal=False)
        _send_state(peer, 2000, x)
        _send_state(peer, 24000, x)
        _drain(link)
        assert [stamp for stamp, _ in link._states] == [4000, 24000]
        assert dict(link.rejected) == {"non_finite": 1, "out_of_range": 1, "wrong_frame": 1,
                                       "no_gimbal_status": 1, "stale": 1}
        stamp, state = link.state_at_or_before(0.03, 0.02)
        assert stamp == pytest.approx(0.004)
        np.testing.assert_allclose(state[POSITION], x[POSITION], atol=1e-4)
        command = np.array([244.0, 11.73, -5.0, 1.22, 0.3, -0.1])
        link.send(0.028, command)
        received = {}
        deadline = time.monotonic() + 5.0
        while len(received) < 2 and time.monotonic() < deadline:
            message = peer.recv_msg()
            if message is not None and message.get_type() in ("SET_ACTUATOR_CONTROL_TARGET",
                                                              "GIMBAL_DEVICE_SET_ATTITUDE"):
                received[message.get_type()] = message
            time.sleep(0.001)
        target = received["SET_ACTUATOR_CONTROL_TARGET"]
        assert target.time_usec == 28000 and target.group_mlx == 0
        thrust, torque = link.scale.thrust_and_torque(target.controls)
        np.testing.assert_allclose([thrust, *torque], command[:4], rtol=1e-6)
        gimbal = received["GIMBAL_DEVICE_SET_ATTITUDE"]
        np.testing.assert_allclose([gimbal.angular_velocity_x, gimbal.angular_velocity_y], [0.3, 0.1], rtol=1e-6)
        counters = link.close()["link"]
        assert set(counters["rejected"]) == set(REJECTIONS)
    finally:
        peer.close()


def test_the_softwares_end_keeps_only_the_last_second_and_the_states_the_log_asked_for(resolved):
    """States every 4 ms over 3 s: the link keeps the last second's (for the reads) and those of the ticks the
    log asked for, whether it asked before their state came (kept when it comes) or after."""
    peer, link = _peer_and_link(resolved)
    try:
        x = resolved.start.multicopter
        assert link.vehicle_state(0.2) is None  # asked before it came
        for k in range(751):
            _send_state(peer, 4000 * k, x)
            if k % 50 == 0:
                _drain(link, 0.02)
            if k == 125:
                _drain(link, 0.05)
                assert link.vehicle_state(0.5) is not None  # asked after it came
        _drain(link)
        assert link.received == 751 and not link.rejected
        assert len(link._by_stamp) == len(link._states) <= 251
        assert link.vehicle_state(0.2) is not None and link.vehicle_state(0.5) is not None
        assert link.vehicle_state(0.1) is None and len(link._logged) == 2
    finally:
        link.close()
        peer.close()


def _command_message(stamp_us: int, controls) -> types.SimpleNamespace:
    return types.SimpleNamespace(time_usec=stamp_us, controls=list(controls) + [0.0] * 4, group_mlx=0)


def test_the_vehicles_end_refuses_bad_commands_by_name(resolved):
    """Non-finite, out-of-range (a torque beyond ±1, a thrust beyond [0, 1]), repeated and older commands are
    refused and counted by name; a good one is taken in newtons."""
    run = _VehicleRun(resolved, f"udpin:127.0.0.1:{_free_port()}", VehicleOptions())
    try:
        run._take_command(_command_message(4000, [0.1, 0.0, 0.0, 0.5]))
        run._take_command(_command_message(8000, [float("nan"), 0.0, 0.0, 0.5]))
        run._take_command(_command_message(8000, [1.5, 0.0, 0.0, 0.5]))
        run._take_command(_command_message(8000, [0.0, 0.0, 0.0, 1.2]))
        run._take_command(_command_message(4000, [0.1, 0.0, 0.0, 0.5]))
        run._take_command(_command_message(2000, [0.1, 0.0, 0.0, 0.5]))
        assert list(run.received) == [4000]
        assert dict(run.rejected) == {"non_finite": 1, "out_of_range": 2, "stale": 2}
        np.testing.assert_allclose(run.received[4000][:2], [244.0, 0.1 * run.scale.torque_N_m[0]])
        assert len(run.received[4000]) == COMMAND_SIZE
    finally:
        run.connection.close()


def test_the_vehicles_failsafe_holds_hover_thrust_and_levels_the_body(resolved):
    """Level: the weight's thrust and no torque. Rolled 20° and turning: the thrust over cos 20°, a torque that
    rolls back against the tilt and damps the rate."""
    x = resolved.start.multicopter.copy()
    x[QUATERNION] = [1.0, 0.0, 0.0, 0.0]
    x[ANGULAR_VELOCITY] = 0.0
    level = failsafe_command(resolved, x)
    weight = resolved.multicopter.mass_kg * resolved.multicopter.gravity_m_s2
    np.testing.assert_allclose(level, [weight, 0.0, 0.0, 0.0, 0.0, 0.0], atol=1e-12)
    roll = np.radians(20.0)
    x[QUATERNION] = [np.cos(roll / 2), np.sin(roll / 2), 0.0, 0.0]
    tilted = failsafe_command(resolved, x)
    assert tilted[0] == pytest.approx(weight / np.cos(roll))
    assert tilted[1] < 0.0 and abs(tilted[2]) < 1e-12
    x[QUATERNION] = [1.0, 0.0, 0.0, 0.0]
    x[ANGULAR_VELOCITY] = [0.0, 0.0, 1.0]
    assert failsafe_command(resolved, x)[3] < 0.0
