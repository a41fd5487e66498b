"""The sim's deformed-arm markers (flexarm_sim.markers): encoding, parameters, the bag.

* the template encoder's bytes deserialize (rclpy and rosbags) to exactly the MarkerArray
  that rclpy builds from the same content, also when the template is reused; the sim's
  frame encoder (shape arrays straight into the template) gives the same bytes;
* a marker rate that is not positive or above the control rate and a negative
  deflection scale are refused with the reason, as construction parameters and through
  the node's parameter service (what ``ros2 param set`` calls);
* ``flexarm run`` records the markers: rosbags reads them back, their count is the
  marker cadence in simulated time and is in summary.json, the beam ends of every
  message are the KIN node positions at the joint_states of the same stamp, and
  animation.gif is written from them.
"""
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("rclpy")
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from rosbags.rosbag2 import Reader  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from flexarm_bringup.run import RunOptions, run_task  # noqa: E402
from flexarm_model import Kinematics  # noqa: E402
from flexarm_model.models import load_model  # noqa: E402
from flexarm_model.shapes import ArmShape  # noqa: E402
from flexarm_sim.markers import (ArmFrameEncoder, MarkerEncoder, arm_specs,  # noqa: E402
                                 encode_marker_array, marker_array_msg, same_markers)
from flexarm_sim.node import SimNode  # noqa: E402

from paths import FLEX2, fresh_domain_id  # noqa: E402

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("model", ["paper_manipulator", FLEX2])
def test_encoder_matches_rclpy_messages(model):
    mech = load_model(model)
    shape = ArmShape(mech)
    enc = MarkerEncoder("world")
    ts = get_typestore(Stores.ROS2_JAZZY)
    rng = np.random.default_rng(3)
    for k in range(3):       # the first builds the template, the others reuse it
        q = np.zeros(mech.n_q)
        q[:mech.n_m] = 0.05 * rng.standard_normal(mech.n_m)
        q[mech.n_m:] = 1e-3 * rng.standard_normal(mech.n_eps)
        geom = shape.shape(q, 10.0)
        specs = arm_specs(geom, shape.nominal(q[:mech.n_m]), rng.normal(size=(k + 1, 3)),
                          f"t = {k:.3f} s   deflection x10", delete_all=k == 0)
        t_ns = 1_000_000_007 * k
        data = enc.encode(specs, t_ns)
        ref = marker_array_msg(specs, t_ns)
        assert same_markers(deserialize_message(data, MarkerArray), ref)
        got = ts.deserialize_cdr(data, "visualization_msgs/msg/MarkerArray")
        beams = [m for m in got.markers if m.ns == "beams"]
        assert len(beams) == len(geom.beams)
        for m, b in zip(beams, geom.beams):
            assert_allclose([(p.x, p.y, p.z) for p in m.points], b.points, rtol=0, atol=0)
    assert enc.rebuilds == 2     # the DELETEALL frame, then one layout for the others


@pytest.mark.parametrize("model", ["paper_manipulator", FLEX2])
def test_frame_encoder_equals_the_general_path(model):
    """ArmFrameEncoder (the sim's path: arrays into a template, no MarkerSpecs per frame)
    gives the bytes of arm_specs + encode_marker_array, frame after frame: the DELETEALL
    frame, reused templates, a text of another length, a tip path that grows."""
    mech = load_model(model)
    shape = ArmShape(mech)
    fast = ArmFrameEncoder(shape, "world", (0.0, 0.0, 1.2))
    rng = np.random.default_rng(5)
    tip = np.zeros((0, 3))
    for k in range(6):
        q = np.zeros(mech.n_q)
        q[:mech.n_m] = 0.05 * rng.standard_normal(mech.n_m)
        q[mech.n_m:] = 1e-3 * rng.standard_normal(mech.n_eps)
        x, _ = shape.coordinates(q, 10.0)
        xn, _ = shape.coordinates(q[:mech.n_m], nominal=True)
        arm = fast.fill(x, xn)
        tip = np.vstack((tip, arm.tip))
        text = f"t = {9.5 + k * 0.25:.3f} s   deflection x10"     # 10.000 s: one more digit
        t_ns = 1_000_000_007 * k
        data = fast.encode(tip, text, t_ns, delete_all=k == 0)
        want = encode_marker_array(arm_specs(shape.shape(q, 10.0),
                                             shape.nominal(q[:mech.n_m]), tip, text,
                                             (0.0, 0.0, 1.2), delete_all=k == 0), t_ns)
        assert data == want, k
    assert fast.fast and fast.rebuilds == 3     # DELETEALL, 9.x s, 10.x s


@pytest.mark.parametrize("name, value, match", [
    ("marker_rate_hz", 0.0, "marker_rate_hz must be > 0"),
    ("marker_rate_hz", -5.0, "marker_rate_hz must be > 0"),
    ("marker_rate_hz", 600.0, "must be <= the control rate rate_hz = 500 Hz"),
    ("marker_rate_hz", float("nan"), "marker_rate_hz must be > 0"),
    ("deflection_scale", -1.0, "deflection_scale must be finite and >= 0"),
    ("deflection_scale", float("inf"), "deflection_scale must be finite and >= 0"),
])
def test_bad_marker_parameters_refused(ros, name, value, match):
    with pytest.raises(ValueError, match=match):
        SimNode(context=ros.context, parameter_overrides=[
            Parameter("model", value=FLEX2), Parameter(name, value=value)])
    sim = ros.add(SimNode(context=ros.context, parameter_overrides=[
        Parameter("model", value=FLEX2)]))
    res = sim.set_parameters([Parameter(name, value=value)])[0]
    assert not res.successful and match.split(" (")[0] in res.reason
    # through the parameter service, as `ros2 param set /flexarm/sim NAME VALUE` does
    client_node = ros.add(rclpy_node(ros, "param_client"))
    cli = client_node.create_client(SetParameters, "/flexarm/sim/set_parameters")
    ros.spin_until(cli.service_is_ready, 30, "the sim's parameter service")
    req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    fut = cli.call_async(req)
    ros.spin_until(fut.done, 30, "set_parameters answer")
    r = fut.result().results[0]
    assert not r.successful and match.split(" (")[0] in r.reason
    ok = Parameter(name, value=12.5).to_parameter_msg()
    fut = cli.call_async(SetParameters.Request(parameters=[ok]))
    ros.spin_until(fut.done, 30, "set_parameters answer")
    assert fut.result().results[0].successful
    got = sim.markers.rate_hz if name == "marker_rate_hz" else sim.markers.scale
    assert got == 12.5


def rclpy_node(ros, name):
    from rclpy.node import Node
    return Node(name, context=ros.context)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "flex2"
    res = run_task(RunOptions(model=FLEX2, out=str(out), tail_s=0.1, n_points=3,
                              marker_rate_hz=50.0), progress=None, domain_id=fresh_domain_id())
    assert res.exit_code == 0, res.summary.get("reason")
    return res


def test_markers_in_the_bag_and_the_summary(run):
    s = json.loads((run.out_dir / "summary.json").read_text())
    steps = s["steps"]
    want = len({k * 2_000_000 // 20_000_000 for k in range(steps + 1)})   # 50 Hz, 500 Hz
    assert s["markers"]["published"] == s["markers"]["in_bag"] == want
    assert s["markers"]["topic"] == "/flexarm/markers" and s["markers"]["rate_hz"] == 50.0
    ts = get_typestore(Stores.ROS2_JAZZY)
    mech = load_model(FLEX2)
    kin = Kinematics(mech, backend="python")
    js, arrays = {}, []
    with Reader(run.bag_path) as reader:
        for conn, t, raw in reader.messages():
            if conn.topic == "/flexarm/joint_states":
                msg = ts.deserialize_cdr(raw, conn.msgtype)
                js[t] = np.array(msg.position)
            elif conn.topic == "/flexarm/markers":
                arrays.append((t, ts.deserialize_cdr(raw, conn.msgtype)))
    assert len(arrays) == want
    beams = [el for el in mech.elements if type(el).__name__ == "PlanarBeam"]
    for t, msg in arrays:
        assert all(m.header.frame_id == "world" for m in msg.markers)
        ns = {m.ns for m in msg.markers}
        assert {"beams", "hinges", "masses", "nominal", "text", "tip_path"} <= ns
        x = kin.solve(js[t], second=False).x     # the joint_states of the same stamp
        for m, el in zip([m for m in msg.markers if m.ns == "beams"], beams):
            for pt, node in ((m.points[0], el.nodes[0]), (m.points[-1], el.nodes[2])):
                assert_allclose([pt.x, pt.y], x[mech.nodes[node].index], rtol=0, atol=1e-9)
        text = next(m.text for m in msg.markers if m.ns == "text")
        assert text == f"t = {t / 1e9:.3f} s   deflection x1"
    assert arrays[0][1].markers[0].action == 3          # DELETEALL first, once
    assert all(m.action == 0 for _, a in arrays[1:] for m in a.markers)
    tip_path = [m for m in arrays[-1][1].markers if m.ns == "tip_path"][0]
    assert len(tip_path.points) == want


def test_animation_written(run):
    s = json.loads((run.out_dir / "summary.json").read_text())
    gif = run.out_dir / "animation.gif"
    assert s["animation"] == str(gif) and gif.stat().st_size > 1000
    assert s["animation_source"] == "markers"
    from PIL import Image
    with Image.open(gif) as im:
        assert im.n_frames == s["animation_frames"] > 1


def test_run_without_markers_animates_from_joint_states(tmp_path):
    """--no-markers: no markers topic in the bag, the summary says so, and the animation is
    drawn from joint_states with the model (flexarm animate on such a bag too)."""
    res = run_task(RunOptions(model=FLEX2, out=str(tmp_path / "run"), tail_s=0.05, n_points=3,
                              markers=False), progress=None, domain_id=fresh_domain_id())
    assert res.exit_code == 0, res.summary.get("reason")
    s = res.summary
    assert s["markers"] is None and "/flexarm/markers" not in s["messages"]
    assert s["animation_source"] == "joint_states", s.get("animation_error")
    from flexarm_bringup.animate import animate
    again = animate(res.bag_path, out=tmp_path / "again.gif", model=FLEX2, max_frames=4,
                    mp4=False)
    assert again["animation_frames"] == 4 and again["animation_source"] == "joint_states"
