"""A twist's state shares storage with a path's origin (TrajState): each starts from zeros."""

from __future__ import annotations

from .helpers import IdealPlant, Session


def _start_circle(s: Session) -> None:
    # an origin away from the robot and turned (x0, y0, theta0, cos0, sin0 all nonzero)
    m = s.reply("START_TRAJECTORY", kind=2, speed_mm_s=200, radius_mm=500, length_mm=0,
                direction=1, laps=0, duration_ms=0, offset_x_mm=300, offset_y_mm=-200,
                offset_heading_mrad=500)  # fmt: skip
    assert m.name == "ACK"


def test_a_twist_after_a_path_ramps_from_rest() -> None:
    s = Session()
    plant = IdealPlant(s.core)
    plant.tick()
    assert s.reply("ARM").name == "ACK"
    _start_circle(s)
    for _ in range(5):
        plant.tick()
    assert s.core.state()["ref_v_mm_s_q10"] == 200 * 1024
    assert s.reply("TWIST", v_mm_s=0, omega_mrad_s=0).name == "ACK"
    st = plant.tick()
    # the twist's command and ramp start at 0, not at the path's origin's bytes
    assert (st["tw_v_mm_s_q10"], st["tw_w_rad_s_q15"]) == (0, 0)
    assert (st["tw_v_target_mm_s_q10"], st["tw_w_target_rad_s_q15"]) == (0, 0)
    assert (st["ref_v_mm_s_q10"], st["ref_omega_rad_s_q15"]) == (0, 0)


def test_the_binding_reports_no_twist_state_while_a_path_runs() -> None:
    s = Session()
    plant = IdealPlant(s.core)
    plant.tick()
    assert s.reply("ARM").name == "ACK"
    assert s.reply("TWIST", v_mm_s=150, omega_mrad_s=700).name == "ACK"
    for _ in range(20):
        plant.tick()
    assert s.core.state()["tw_w_rad_s_q15"] != 0
    _start_circle(s)
    st = plant.tick()
    assert st["traj_kind"] == 2 and st["ref_v_mm_s_q10"] == 200 * 1024
    # the storage holds the circle's origin now; the binding reports the twist's fields as 0
    names = ("tw_v_mm_s_q10", "tw_w_rad_s_q15", "tw_v_target_mm_s_q10", "tw_w_target_rad_s_q15")
    assert [st[n] for n in names] == [0, 0, 0, 0]
