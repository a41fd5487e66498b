"""JointState conversions of the simulator's measurements and of the controller's du.

``joint_states`` (sensor_msgs/JointState) names every generalized coordinate
of the model in the order q = (e^m, eps^m): the actuator names
(``mech.input_names``, e.g. e1, e2, e3) then the flexible deformations
(``mech.flexible_names``, e.g. ``upper_arm.bending_xz_p``). ``position`` is q
(m, rad), ``velocity`` q_dot, ``effort`` the actuator force held over the
last step (N, N m) and, for the flexible entries, the elastic stress
resultant K_eps eps.

``delta_u`` (sensor_msgs/JointState) carries the controller's correction du
in ``effort`` only, one entry per actuator (names = actuator names, or empty
for the model order), stamped with the stamp of the measurement it answers.

``servo`` (sensor_msgs/JointState, topic :data:`flexarm_ros.topics.SERVO`) is the controller's
command to the servo drives for one control period [t_k, t_{k+1}] (controller
``servo``, sim ``drives:=servo``; :mod:`flexarm_model.servo`), stamped t_k (the
measurement it answers), names = the actuator names (n_m), and

- ``position`` (2 n_m): e0(t_k) then e0(t_{k+1}) (m, rad);
- ``velocity`` (2 n_m): e0_dot(t_k) then e0_dot(t_{k+1});
- ``effort`` (2 n_m^2): Kp then Kv, each row-major (N/m, N s/m; per rad).

The nodes publish these streams as serialized bytes from fixed templates and
take them raw (:mod:`flexarm_ros.cdr`); :meth:`JointStateReader.read_raw`
and :meth:`DeltaUReader.read_raw` read a message of the expected layout at
fixed offsets and hand anything else to rclpy's deserializer and the same
checks as :meth:`JointStateReader.read` and :func:`parse_delta_u`.
"""
import math

import numpy as np
from sensor_msgs.msg import JointState

from flexarm_ros import cdr
from flexarm_ros.messages import BadMessage, stamp_ns, time_msg
from flexarm_model.servo import ServoCommand


def joint_state_msg(names, meas, frame_id=""):
    """JointState of a :class:`flexarm_sim.core.Measurement`."""
    msg = JointState()
    msg.header.stamp = time_msg(meas.t_ns)
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.position = meas.q.tolist()
    msg.velocity = meas.q_dot.tolist()
    msg.effort = meas.effort.tolist()
    return msg


def delta_u_msg(names, du, t_ns):
    """JointState with effort = du (n_m,), stamped ``t_ns``."""
    msg = JointState()
    msg.header.stamp = time_msg(t_ns)
    msg.name = list(names)
    msg.effort = [float(v) for v in du]
    return msg


def _finite(values, what):
    for i, v in enumerate(values):
        if not math.isfinite(v):
            raise BadMessage(f"{what}[{i}] is {v}: not finite")


def parse_delta_u(msg, actuator_names):
    """(t_ns, du) from a delta_u message, du in the model's actuator order.

    Raises
    ------
    BadMessage
        Wrong size, unknown or repeated joint names, non-finite values.
    """
    n = len(actuator_names)
    effort = list(msg.effort)
    if len(effort) != n:
        raise BadMessage(f"delta_u has {len(effort)} efforts, expected {n} "
                         f"(actuators {', '.join(actuator_names)})")
    _finite(effort, "delta_u effort")
    names = list(msg.name)
    if not names or names == list(actuator_names):
        du = np.array(effort, float)
    else:
        if len(names) != n:
            raise BadMessage(f"delta_u names {names} and {n} efforts do not match")
        unknown = [nm for nm in names if nm not in actuator_names]
        if unknown:
            raise BadMessage(f"delta_u names unknown joints {unknown}; actuators: "
                             f"{', '.join(actuator_names)}")
        if len(set(names)) != n:
            raise BadMessage(f"delta_u names a joint twice: {names}")
        du = np.empty(n)
        for nm, v in zip(names, effort):
            du[actuator_names.index(nm)] = v
    return stamp_ns(msg.header.stamp), du


def _deserialize(data, what):
    try:
        return cdr.deserialize(data, JointState)
    except ValueError as exc:
        raise BadMessage(f"{what}: {exc}") from None


class DeltaUReader:
    """:func:`parse_delta_u` of serialized delta_u messages (``raw=True`` subscriptions).

    The layout the controller publishes (names = actuators, effort only) is
    read at fixed offsets; any other message is deserialized and parsed by
    :func:`parse_delta_u`, with the same errors.
    """

    def __init__(self, actuator_names, logger=None):
        self.actuator_names = tuple(actuator_names)
        n = len(self.actuator_names)
        self.codec = cdr.make(cdr.JointStateCodec, self.actuator_names, "", 0, 0, n,
                              logger=logger)
        self.fast = 0            # messages read on the fast path

    def read_raw(self, data):
        """(t_ns, du) of serialized delta_u ``data``; raises :class:`BadMessage`."""
        if self.codec is not None:
            r = self.codec.decode(data)
            if r is not None and np.isfinite(r[3]).all():
                self.fast += 1
                return r[0], r[3]
        return parse_delta_u(_deserialize(data, "delta_u"), self.actuator_names)


class JointStateReader:
    """Pick the actuator positions and velocities out of joint_states messages.

    Parameters
    ----------
    actuator_names : sequence of str
        Joints that must be present (``mech.input_names``).
    known_names : sequence of str
        Every joint name the model has (actuators and flexible deformations);
        a message naming any other joint is rejected.
    """

    def __init__(self, actuator_names, known_names, logger=None):
        self.actuator_names = list(actuator_names)
        self.known = set(known_names)
        self._layout = None      # (names tuple, index array) of the last good message
        self._codec = None       # cdr codec of that layout (read_raw's fast path)
        self._logger = logger
        self.fast = 0            # messages read on the fast path

    def read(self, msg):
        """(t_ns, e, e_dot) (n_m,) from a JointState; raises :class:`BadMessage`."""
        names = tuple(msg.name)
        pos, vel = msg.position, msg.velocity
        if len(pos) != len(names) or len(vel) != len(names):
            raise BadMessage(f"joint_states has {len(names)} names, {len(pos)} positions and "
                             f"{len(vel)} velocities; they must be equal")
        if self._layout is None or self._layout[0] != names:
            unknown = [nm for nm in names if nm not in self.known]
            if unknown:
                raise BadMessage(f"joint_states names unknown joints {unknown[:5]}"
                                 f"{' ...' if len(unknown) > 5 else ''}: not in this model")
            missing = [nm for nm in self.actuator_names if nm not in names]
            if missing:
                raise BadMessage(f"joint_states lacks actuator joints {missing}")
            if len(set(names)) != len(names):
                raise BadMessage("joint_states names a joint twice")
            self._layout = (names, np.array([names.index(nm) for nm in self.actuator_names]))
        idx = self._layout[1]
        e = np.asarray(pos, float)[idx]
        e_dot = np.asarray(vel, float)[idx]
        if not (np.all(np.isfinite(e)) and np.all(np.isfinite(e_dot))):
            raise BadMessage(f"joint_states actuator positions/velocities not finite: "
                             f"e = {e.tolist()}, e_dot = {e_dot.tolist()}")
        return stamp_ns(msg.header.stamp), e, e_dot

    def read_raw(self, data):
        """:meth:`read` of a serialized JointState (``raw=True`` subscriptions).

        A message with the layout (names, frame, array lengths) of the last good
        one is read at fixed offsets; any other is deserialized and checked by
        :meth:`read`, and, if good, its layout becomes the fast one.
        """
        codec = self._codec
        if codec is not None:
            r = codec.decode(data)
            if r is not None:
                idx = self._layout[1]
                e, e_dot = r[1][idx], r[2][idx]
                if np.isfinite(e).all() and np.isfinite(e_dot).all():
                    self.fast += 1
                    return r[0], e, e_dot
        msg = _deserialize(data, "joint_states")
        out = self.read(msg)
        if codec is None or not codec.matches(data):
            self._codec = cdr.make(cdr.JointStateCodec.like, msg, logger=self._logger)
        return out


# ---------------------------------------------------------------------- servo commands
def servo_arrays(cmd):
    """(position, velocity, effort) of the ``servo`` JointState of a ServoCommand."""
    return (cmd.e0.reshape(-1), cmd.e0_dot.reshape(-1),
            np.concatenate((cmd.Kp.reshape(-1), cmd.Kv.reshape(-1))))


def servo_msg(names, cmd):
    """The ``servo`` JointState of a :class:`flexarm_model.servo.ServoCommand`."""
    msg = JointState()
    msg.header.stamp = time_msg(cmd.t_ns)
    msg.name = list(names)
    pos, vel, eff = servo_arrays(cmd)
    msg.position, msg.velocity, msg.effort = pos.tolist(), vel.tolist(), eff.tolist()
    return msg


def parse_servo(msg, actuator_names):
    """ServoCommand of a ``servo`` message; raises :class:`BadMessage` with the reason."""
    n = len(actuator_names)
    if list(msg.name) != list(actuator_names):
        raise BadMessage(f"servo names {list(msg.name)} differ from the model's actuators "
                         f"{list(actuator_names)}")
    for key, want in (("position", 2 * n), ("velocity", 2 * n), ("effort", 2 * n * n)):
        got = len(getattr(msg, key))
        if got != want:
            raise BadMessage(f"servo has {got} {key} entries, expected {want}"
                             + (" (Kp and Kv, row-major)" if key == "effort" else
                                " (t_k then t_k+1, one per actuator)"))
    return _servo_command(stamp_ns(msg.header.stamp), np.asarray(msg.position, float),
                          np.asarray(msg.velocity, float), np.asarray(msg.effort, float), n)


def _servo_command(t_ns, pos, vel, eff, n):
    try:
        return ServoCommand(t_ns, pos.reshape(2, n), vel.reshape(2, n),
                            eff[:n * n].reshape(n, n), eff[n * n:].reshape(n, n))
    except ValueError as exc:
        raise BadMessage(str(exc)) from None


class ServoReader:
    """:func:`parse_servo` of serialized ``servo`` messages (``raw=True`` subscriptions);
    the layout the controller publishes is read at fixed offsets."""

    def __init__(self, actuator_names, logger=None):
        self.actuator_names = tuple(actuator_names)
        n = self.n = len(self.actuator_names)
        self.codec = cdr.make(cdr.JointStateCodec, self.actuator_names, "", 2 * n, 2 * n,
                              2 * n * n, logger=logger)
        self.fast = 0

    def read_raw(self, data):
        """(t_ns, ServoCommand) of serialized ``data``; raises :class:`BadMessage`."""
        if self.codec is not None:
            r = self.codec.decode(data)
            if r is not None:
                self.fast += 1
                return r[0], _servo_command(r[0], r[1], r[2], r[3], self.n)
        cmd = parse_servo(_deserialize(data, "servo"), self.actuator_names)
        return cmd.t_ns, cmd

