"""Small mechanisms built with the Python API for the INVDYN / LINEAR tests.

Every builder returns a finalized :class:`flexarm_model.Mechanism`; the
parameters are SI and chosen so that closed-form references exist.
"""
import numpy as np

from flexarm_model import Mechanism
from flexarm_model.elements import (NodeInertia, PlanarBeam, PlanarHinge, PointMass,
                                    SpatialBeam, SpatialHinge)

G = 9.81


def planar_pendulum(L=0.8, m_tip=2.0, rhoA=1.5, g=G):
    """Rigid planar pendulum: hinge ``theta`` at the origin, uniform rod of length L, tip mass.

    theta = 0 with the rod along +x; gravity along -y.
    """
    M = Mechanism(dim=2, gravity=(0.0, -g), name="pendulum")
    M.add_point("O", (0.0, 0.0), fixed=True)
    M.add_frame("f_ground", 0.0, fixed=True)
    M.add_frame("f_rod", 0.0)
    M.add_point("T", (L, 0.0))
    M.add_frame("f_T", 0.0)
    M.add_element(PlanarHinge("hinge", ("f_ground", "f_rod"), 2), roles={"rotation": ("input", "theta")})
    rod = M.add_element(PlanarBeam("rod", ("O", "f_rod", "T", "f_T"), 2))
    rod.set_section(rhoA=rhoA)
    M.add_element(PointMass("tip_mass", ("T",), 2, m=m_tip))
    M.add_output("tip", "T")
    return M.finalize()


def planar_two_link(L1=1.0, L2=0.8, rhoA1=3.0, rhoA2=2.0, m_tip=1.5, g=G, n_el=1,
                    flexible=False, EI=(2.0e4, 1.0e4), alpha=0.0):
    """Planar two-link arm: shoulder ``e1`` (absolute), elbow ``e2`` (relative), tip mass.

    Links along +x at e = 0, gravity along -y. With ``flexible`` the links are
    Euler-Bernoulli beams (``n_el`` elements each, EI given per link) with rigid
    elongation; the hinges are at the link ends.
    """
    M = Mechanism(dim=2, gravity=(0.0, -g), name="two_link")
    M.add_point("O", (0.0, 0.0), fixed=True)
    M.add_frame("f_ground", 0.0, fixed=True)
    x = 0.0
    prev_point = "O"
    for link, (L, rhoA, ei) in enumerate(((L1, rhoA1, EI[0]), (L2, rhoA2, EI[1])), start=1):
        hinge_frame = f"h{link}"
        M.add_frame(hinge_frame, 0.0)
        M.add_element(PlanarHinge(f"hinge{link}", ("f_ground" if link == 1 else f"end{link - 1}",
                                                   hinge_frame), 2),
                      roles={"rotation": ("input", f"e{link}")})
        frame, point = hinge_frame, prev_point
        for k in range(n_el):
            x += L / n_el
            p_next = f"p{link}_{k + 1}"
            f_next = f"end{link}" if k == n_el - 1 else f"f{link}_{k + 1}"
            M.add_point(p_next, (x, 0.0))
            M.add_frame(f_next, 0.0)
            roles = ({"bending_p": ("flexible", f"link{link}.el{k + 1}.bp"),
                      "bending_q": ("flexible", f"link{link}.el{k + 1}.bq")} if flexible else None)
            b = M.add_element(PlanarBeam(f"link{link}_{k + 1}", (point, frame, p_next, f_next), 2),
                              roles=roles)
            b.set_section(rhoA=rhoA, EI=ei, EA=1e9)
            if alpha:
                b.set_damping(alpha)
            frame, point = f_next, p_next
        prev_point = point
    M.add_element(PointMass("tip_mass", (prev_point,), 2, m=m_tip))
    M.add_output("tip", prev_point)
    return M.finalize()


def planar_cantilever(n_el, L=1.0, EI=50.0, rhoA=0.8, g=0.0):
    """Clamped planar cantilever, n_el Hermite beam elements, rigid elongation, no actuator."""
    M = Mechanism(dim=2, gravity=(0.0, -g), name=f"cantilever{n_el}")
    M.add_point("n0", (0.0, 0.0), fixed=True)
    M.add_frame("f0", 0.0, fixed=True)
    for i in range(1, n_el + 1):
        M.add_point(f"n{i}", (i * L / n_el, 0.0))
        M.add_frame(f"f{i}", 0.0)
        b = M.add_element(PlanarBeam(f"b{i}", (f"n{i - 1}", f"f{i - 1}", f"n{i}", f"f{i}"), 2),
                          roles={"bending_p": "flexible", "bending_q": "flexible"})
        b.set_section(EA=1e9, EI=EI, rhoA=rhoA)
    M.add_output("tip", f"n{n_el}")
    return M.finalize()


def rotating_beam(n_el, L=1.0, EI=10.0, rhoA=0.5, free_hub=False, hub_J=0.05):
    """Spatial cantilever on a hub turning about z at the origin (hub radius 0).

    Hub hinge ``hub`` (input) about z; the beam lies along +x; flapwise
    bending is in x-z (EIy), chordwise in x-y (EIz, same value); elongation
    and torsion rigid; no gravity. Flexible names ``b<i>.flap_p`` ... .
    ``hub_J``: rotary inertia of the hub frame (kg m^2) about z.
    """
    M = Mechanism(dim=3, gravity=(0.0, 0.0, 0.0), name=f"rotating_beam{n_el}")
    M.add_point("n0", (0.0, 0.0, 0.0), fixed=True)
    M.add_frame("ground", fixed=True)
    M.add_frame("f0")
    M.add_element(SpatialHinge("hub", ("ground", "f0"), axis=(0, 0, 1)),
                  roles={"rotation": ("input", "hub")})
    M.add_element(NodeInertia("hub_inertia", ("f0",), 3, J=np.diag([hub_J, hub_J, hub_J])))
    for i in range(1, n_el + 1):
        M.add_point(f"n{i}", (i * L / n_el, 0.0, 0.0))
        M.add_frame(f"f{i}")
        b = M.add_element(SpatialBeam(f"b{i}", (f"n{i - 1}", f"f{i - 1}", f"n{i}", f"f{i}"),
                                      orientation=(0, 1, 0)),
                          roles={"bending_xz_p": ("flexible", f"b{i}.flap_p"),
                                 "bending_xz_q": ("flexible", f"b{i}.flap_q"),
                                 "bending_xy_p": ("flexible", f"b{i}.chord_p"),
                                 "bending_xy_q": ("flexible", f"b{i}.chord_q")})
        b.set_section(EA=1e9, GJ=1e6, EIy=EI, EIz=EI, rhoA=rhoA)
    M.add_output("tip", f"n{n_el}")
    return M.finalize()


def hinge_chain(J=(0.3, 0.2)):
    """Exactly linear system: two planar hinges in series carrying node inertias.

    e1 = phi1, e2 = phi2 - phi1, kinetic energy (J1 phi1_dot^2 + J2 phi2_dot^2)/2, no
    forces: Mbar = [[J1 + J2, J2], [J2, J2]] constant.
    """
    M = Mechanism(dim=2, gravity=(0.0, -G), name="hinge_chain")
    M.add_frame("f0", 0.0, fixed=True)
    M.add_frame("f1", 0.0)
    M.add_frame("f2", 0.0)
    M.add_element(PlanarHinge("h1", ("f0", "f1"), 2), roles={"rotation": ("input", "e1")})
    M.add_element(PlanarHinge("h2", ("f1", "f2"), 2), roles={"rotation": ("input", "e2")})
    M.add_element(NodeInertia("J1", ("f1",), 2, J=J[0]))
    M.add_element(NodeInertia("J2", ("f2",), 2, J=J[1]))
    return M.finalize()


def spatial_arm(L=1.0, EIy=2.0e3, EIz=8.0e3, rhoA=2.0, m_tip=5.0, g=G, flexible=True):
    """Spatial one-link arm: base hinge ``base`` about z, shoulder hinge ``shoulder`` about y,
    a beam of length L along +x with a tip mass; gravity along -z.

    In-plane bending (vertical x-z plane of the arm, EIy) is felt by the shoulder; out-of-plane
    bending (EIz) by the base. Elongation and torsion rigid.
    """
    M = Mechanism(dim=3, gravity=(0.0, 0.0, -g), name="spatial_arm")
    M.add_point("O", (0.0, 0.0, 0.0), fixed=True)
    M.add_frame("ground", fixed=True)
    M.add_frame("f_base")
    M.add_frame("f_sh")
    M.add_point("T", (L, 0.0, 0.0))
    M.add_frame("f_T")
    M.add_element(SpatialHinge("base", ("ground", "f_base"), axis=(0, 0, 1)),
                  roles={"rotation": ("input", "base")})
    M.add_element(SpatialHinge("shoulder", ("f_base", "f_sh"), axis=(0, 1, 0)),
                  roles={"rotation": ("input", "shoulder")})
    roles = ({"bending_xz_p": ("flexible", "arm.inplane_p"), "bending_xz_q": ("flexible", "arm.inplane_q"),
              "bending_xy_p": ("flexible", "arm.outplane_p"), "bending_xy_q": ("flexible", "arm.outplane_q")}
             if flexible else None)
    b = M.add_element(SpatialBeam("arm", ("O", "f_sh", "T", "f_T"), orientation=(0, 1, 0)), roles=roles)
    b.set_section(EA=1e9, GJ=1e6, EIy=EIy, EIz=EIz, rhoA=rhoA)
    M.add_element(PointMass("tip_mass", ("T",), 3, m=m_tip))
    M.add_output("tip", "T")
    return M.finalize()
