"""Everything at once, for ``fwemu analyse``: :func:`analyse` and :func:`format_report`."""

import dataclasses
import time

import numpy as np

from ..layouts import EXTENDED_MULTICOPTER, GIMBAL_PITCH, GIMBAL_ROLL
from ..models.drag import drag_coefficients
from ..models.params import MulticopterParams
from ..scenario.resolve import ResolvedScenario, resolve
from .linearisation import (
    brunovsky_check,
    brunovsky_check_at_reference,
    controllability_analysis,
    hover_reference,
    scenario_reference,
)
from .relative_degree import (
    camera_output_map,
    constructed_singular_states,
    extended_decoupling_determinant,
    random_extended_state,
    relative_degree_analysis,
    rotational_input_map,
    symbolic_extended_model,
    symbolic_static_model,
    symbolic_three_axis_model,
    three_axis_state,
)


def drag_analysis(params: MulticopterParams, states: list, rng: np.random.Generator) -> dict:
    """The extended system with the vehicle file's rotor drag: relative degree, decoupling rank, the closed-form
    determinant against the symbolic one at ``states``, and the rank on the constructed singular states.

    The body drag's ``|u|`` makes the symbolic Lie derivatives too slow to take here; its coupling has the
    same form with ``E = diag(d + c|u|)`` (``docs/model.md``), and the closed loop's exactness with it is
    tested (``tests/test_drag.py``)."""
    rotor = dataclasses.replace(params, drag_model="rotor")
    if drag_coefficients(rotor) is None:
        return {"drag_analysed": "none: the vehicle file gives no rotor drag"}
    if not states:
        return {"drag_analysed": "skipped: no drag samples asked"}
    singular = constructed_singular_states(rotor, rng)
    # One symbolic derivation, evaluated at the sampled and the singular states together.
    evaluated = list(states) + list(singular.values())
    result = relative_degree_analysis(symbolic_extended_model(rotor), [x for x, _ in evaluated],
                                      [c for _, c in evaluated])
    errors = [abs(np.linalg.det(D) / extended_decoupling_determinant(x, c, rotor) - 1.0)
              for D, (x, c) in zip(result.decoupling, states)]
    singular_ranks = dict(zip(singular, result.decoupling_ranks[len(states):]))
    d = np.asarray(rotor.drag.rotor_kg_s, dtype=float)
    weight = rotor.mass_kg * rotor.gravity_m_s2
    return {
        "drag_analysed": f"rotor drag D = diag({', '.join(f'{v:g}' for v in d)}) N/(m/s) (the vehicle file's)",
        "drag_relative_degree": result.relative_degree,
        "drag_decoupling_rank": int(min(result.decoupling_ranks[:len(states)])),
        "drag_decoupling_determinant": (
            "det[[M00, T + M01, M02], [M10 − T, M11, M12], [0, −b3·c2, b2·c2]] / (m^3 Jxx Jyy Jzz), M = [E u]× − "
            "E [u]×, E = diag(d + c|u|), u = R_WMᵀ v_WM; with e_x = e_y: (T + (e_x − e_z) u_z)^2 (b2·c2) / "
            "(m^3 Jxx Jyy Jzz)"),
        "drag_decoupling_determinant_max_relative_error": float(max(errors)),
        "drag_singular_set": ("T + (e_x − e_z) u_z = 0 or b2·c2 = 0: the thrust no longer vanishes from the "
                              "snap at T = 0 where u_z ≠ 0; it does where the thrust equals (e_z − e_x) u_z"),
        "drag_decoupling_rank_on_singular_set": singular_ranks,
        "drag_singular_body_velocity_at_hover_m_s": (float(weight / (d[2] - d[0])) if d[2] != d[0] else None),
    }


def analyse(resolved: ResolvedScenario, samples: int = 50, seed: int = 0,
            linearise_at_s: float | None = None, drag_samples: int = 6) -> dict:
    """Runs every analysis of a scenario's multicopter and flight; returns a JSON-ready dict (``fwemu analyse``).

    Args:
        resolved: the scenario (its multicopter for the symbolic checks; its
            flight for the linearisations).
        samples: random states for the relative-degree and rank checks.
        seed: their random seed.
        drag_samples: of those, the states at which the system with the vehicle's rotor drag is checked.
        linearise_at_s: the time (s) of the flight at which the closed loop is
            linearised (default: half the duration); controllability is also
            ranked at the start (t = 0) and at hover.
    """
    start = time.perf_counter()
    params = dataclasses.replace(resolved.multicopter, drag_model="none")  # the paper's model; the drag's follow
    t_linear = resolved.scenario.duration_s / 2 if linearise_at_s is None else linearise_at_s
    rng = np.random.default_rng(seed)
    states = [random_extended_state(rng, params) for _ in range(samples)]
    result = {"scenario": resolved.scenario.name, "linearised_at_s": t_linear, "samples": samples,
              **_relative_degree_section(params, states, rng),
              **drag_analysis(resolved.multicopter, states[:drag_samples], rng),
              **_input_map_section(states),
              **_linearisation_section(resolved, t_linear)}
    result["analysis_time_s"] = time.perf_counter() - start
    return result


def _relative_degree_section(params: MulticopterParams, states: list, rng: np.random.Generator) -> dict:
    """The symbolic checks at the random ``states`` (``(x̂, c)`` pairs): the static, extended and three-axis
    systems' relative degrees and decoupling ranks, the decoupling determinant against its closed form, and the
    rank on the constructed singular states (``rng`` draws the camera rolls and those states)."""
    references = [c for _, c in states]
    static = relative_degree_analysis(symbolic_static_model(params), [x[EXTENDED_MULTICOPTER] for x, _ in states],
                                      references)
    extended_model = symbolic_extended_model(params)
    extended = relative_degree_analysis(extended_model, [x for x, _ in states], references)
    determinant_errors = [abs(np.linalg.det(D) / extended_decoupling_determinant(x, c, params) - 1.0)
                          for D, (x, c) in zip(extended.decoupling, states)]
    three_axis_states = [three_axis_state(x, rng.uniform(-np.pi, np.pi)) for x, _ in states]
    three_axis = relative_degree_analysis(symbolic_three_axis_model(params), three_axis_states, references)
    three_axis_determinant_errors = [abs(np.linalg.det(D) / extended_decoupling_determinant(x, c, params) - 1.0)
                                     for D, (x, c) in zip(three_axis.decoupling, states)]
    singular = constructed_singular_states(params, rng)
    singular_ranks = {name: relative_degree_analysis(extended_model, [x], [c]).decoupling_ranks[0]
                      for name, (x, c) in singular.items()}
    return {
        "static_relative_degree": static.relative_degree,
        "static_relative_degree_sum": int(sum(static.relative_degree)),
        "static_state_dimension": static.state_dimension,
        "static_degrees_of_freedom": static.degrees_of_freedom,
        "static_decoupling_rank": int(max(static.decoupling_ranks)),
        "static_decoupling_rank_min": int(min(static.decoupling_ranks)),
        "static_decoupling_singular_why": (
            "the position rows L_g L_f p = b3/m [1, 0, 0, 0, 0, 0] all lie in the thrust column: thrust "
            "is the only input in p̈, so the three position rows span one dimension and rank Δ = 4 < 6 "
            "at every state"),
        "paper_static_relative_degree": [2, 2, 2, 1, 1, 1],
        "paper_static_N": 14,
        "extended_relative_degree": extended.relative_degree,
        "extended_relative_degree_sum": int(sum(extended.relative_degree)),
        "extended_state_dimension": extended.state_dimension,
        "extended_degrees_of_freedom": extended.degrees_of_freedom,
        "extended_decoupling_rank": int(min(extended.decoupling_ranks)),
        "extended_decoupling_determinant": "T^2 (b2·c2) / (m^3 Jxx Jyy Jzz); on h = b1·c2 = 0, b2·c2 = cos(phi_G)",
        "extended_decoupling_determinant_max_relative_error": float(max(determinant_errors)),
        "extended_singular_set": "T = 0 or b2·c2 = 0 (cos(phi_G) = 0 on h = 0)",
        "extended_decoupling_rank_on_singular_set": singular_ranks,
        "three_axis_relative_degree": three_axis.relative_degree,
        "three_axis_relative_degree_sum": int(sum(three_axis.relative_degree)),
        "three_axis_state_dimension": three_axis.state_dimension,
        "three_axis_degrees_of_freedom": three_axis.degrees_of_freedom,
        "three_axis_decoupling_rank": int(min(three_axis.decoupling_ranks)),
        "three_axis_decoupling_determinant": "T^2 (b2·p2) / (m^3 Jxx Jyy Jzz), p2 the virtual camera's y axis; "
                                             "on h = b1·p2 = 0, b2·p2 = cos(phi_G)",
        "three_axis_decoupling_determinant_max_relative_error": float(max(three_axis_determinant_errors)),
        "three_axis_singular_set": (
            "T = 0, and cos(phi_G) = 0 with phi_G = asin(p2·f̂) the virtual roll, which the redundancy flow "
            "holds near 0; it is reached only where the flow cannot follow: f̂ sweeping past the optical "
            "axis and leaving it faster than k rho^2 (docs/model.md)"),
        "paper_three_axis_remark": (
            "refuted as stated: no three-joint chain reaches every attitude without a lock (T^3 cannot cover "
            "SO(3)), and T = 0 stays singular whatever the gimbal; along a trajectory the body's yaw, a fourth "
            "rotational degree of freedom, lets the redundancy flow keep the lock away, except on the "
            "residual set above"),
    }


def _input_map_section(states: list) -> dict:
    """The rotational input map and the camera's output map: their determinants, and their ranks at the random
    ``states`` and at the gimbal's lock."""
    rotational = rotational_input_map()
    roll_samples = [x[GIMBAL_ROLL] for x, _ in states]
    camera_ranks = [int(np.linalg.matrix_rank(camera_output_map(x[GIMBAL_ROLL], x[GIMBAL_PITCH]))) for x, _ in states]
    return {
        "rotational_map_determinant": rotational.determinant_text,
        "rotational_map": str(np.array([[str(e) for e in row] for row in rotational.matrix]).tolist()),
        "paper_rotational_map": rotational.paper_matrix_text,
        "paper_rotational_map_determinant": rotational.paper_determinant_text,
        "camera_output_map_rank": int(min(camera_ranks)),
        "camera_output_map_rank_at_cos_phi_zero": int(np.linalg.matrix_rank(camera_output_map(np.pi / 2, 0.3))),
        "gimbal_roll_samples_deg": [float(np.degrees(min(roll_samples))), float(np.degrees(max(roll_samples)))],
    }


def _linearisation_section(resolved: ResolvedScenario, t_linear: float) -> dict:
    """The closed loop linearised (the two-axis loop for a three-axis scenario): the Brunovsky check at hover and
    at ``t_linear`` (s), and the controllability at hover and at the start."""
    linearised = resolved
    if resolved.gimbal == "three_axis":  # the linearisations are of the two-axis closed loop
        linearised = resolve(dataclasses.replace(resolved.scenario, multicopter=dataclasses.replace(
            resolved.scenario.multicopter, gimbal="two_axis")))
    brunovsky = [brunovsky_check_at_reference(linearised, hover_reference(), "hover"),
                 brunovsky_check(linearised, t_linear)]
    controllability = [controllability_analysis(linearised, hover_reference(), "hover"),
                       controllability_analysis(linearised, scenario_reference(linearised, 0.0),
                                                f"{resolved.scenario.name} at t = 0 s")]
    return {
        "linearised_gimbal": linearised.gimbal,
        "linearised_gimbal_why": ("the scenario's" if linearised is resolved else
                                  "the three-axis closed loop is not linearised here; its relative degrees and "
                                  "decoupling above are symbolic"),
        "brunovsky_check_passed": bool(all(b.passed for b in brunovsky)),
        "brunovsky": {b.point: {"passed": b.passed, "max_deviation": b.max_deviation} for b in brunovsky},
        "controllability_rank": int(min(c.controllability_rank for c in controllability)),
        "controllability": {c.point: {"state_dimension": c.state_dimension, "minimal_dimension": c.minimal_dimension,
                                      "rank": c.controllability_rank, "pbh_rank_min": c.pbh_rank_min,
                                      "rank_in_17_plain_coordinates": c.full_coordinates_rank,
                                      "smallest_scaled_singular_value": float(c.singular_values[-1])}
                            for c in controllability},
        "controllability_coordinates": "tangent space: the quaternion replaced by a rotation vector (16 of 17)",
    }


def format_report(result: dict) -> str:
    """Returns the readable table that ``fwemu analyse`` prints."""
    def ok(flag: bool) -> str:
        return "ok" if flag else "FAILED"

    rows = [
        ("static r (plant alone)", f"{result['static_relative_degree']}, Σ = {result['static_relative_degree_sum']} "
                                   f"vs {result['static_degrees_of_freedom']} DOF ({result['static_state_dimension']} states)"),
        ("  paper", f"{result['paper_static_relative_degree']}, N = {result['paper_static_N']}"),
        ("static decoupling rank", f"{result['static_decoupling_rank']} of 6 at all {result['samples']} states "
                                   "(singular everywhere)"),
        ("extended r̂ (with compensator)", f"{result['extended_relative_degree']}, Σ = "
                                          f"{result['extended_relative_degree_sum']} = N̂ = "
                                          f"{result['extended_degrees_of_freedom']} DOF "
                                          f"({result['extended_state_dimension']} states)"),
        ("extended decoupling rank", f"{result['extended_decoupling_rank']} of 6 at all {result['samples']} states"),
        ("det Δ̂", result["extended_decoupling_determinant"]),
        ("  closed form vs numeric", f"max relative error {result['extended_decoupling_determinant_max_relative_error']:.1e}"),
        ("singular set", result["extended_singular_set"]),
        ("  rank there", ", ".join(f"{k}: {v}" for k, v in result["extended_decoupling_rank_on_singular_set"].items())),
        ("three-axis r̂", f"{result['three_axis_relative_degree']}, Σ = {result['three_axis_relative_degree_sum']}"
                         f" = N̂ = {result['three_axis_degrees_of_freedom']} DOF "
                         f"({result['three_axis_state_dimension']} states); decoupling rank "
                         f"{result['three_axis_decoupling_rank']} of 7"),
        ("  det Δ̂", f"{result['three_axis_decoupling_determinant']} (numeric vs closed form "
                    f"{result['three_axis_decoupling_determinant_max_relative_error']:.1e})"),
        ("  singular set", result["three_axis_singular_set"]),
        ("  paper's remark", result["paper_three_axis_remark"]),
        *([("with drag", result["drag_analysed"]),
           ("  r̂, decoupling rank", f"{result['drag_relative_degree']}, rank {result['drag_decoupling_rank']} of 6"),
           ("  det Δ̂", f"{result['drag_decoupling_determinant']} (numeric vs closed form "
                       f"{result['drag_decoupling_determinant_max_relative_error']:.1e})"),
           ("  singular set", result["drag_singular_set"]),
           ("  rank there", ", ".join(f"{k}: {v}" for k, v in result["drag_decoupling_rank_on_singular_set"].items())),
           ("  at hover thrust", f"singular at a body velocity u_z = {result['drag_singular_body_velocity_at_hover_m_s']:.3g}"
                                 " m/s along the thrust axis")]
          if "drag_relative_degree" in result else [("with drag", result["drag_analysed"])]),
        ("rotational map det", f"{result['rotational_map_determinant']} (paper: {result['paper_rotational_map_determinant']})"),
        ("camera output map J rank", f"{result['camera_output_map_rank']} (at cos φ_G = 0: "
                                     f"{result['camera_output_map_rank_at_cos_phi_zero']})"),
        ("linearised with", f"{result['linearised_gimbal']} gimbal ({result['linearised_gimbal_why']})"),
        ("Brunovsky form", ", ".join(f"{k}: {ok(v['passed'])} (max dev {v['max_deviation']:.1e})"
                                     for k, v in result["brunovsky"].items())),
        ("controllability rank", ", ".join(f"{k}: {v['rank']} of {v['minimal_dimension']} (PBH {v['pbh_rank_min']};"
                                           f" {v['rank_in_17_plain_coordinates']} of 17 in plain coordinates)"
                                           for k, v in result["controllability"].items())),
        ("analysis time", f"{result['analysis_time_s']:.1f} s"),
    ]
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)
