"""Write the synthetic cases from invrecon's own forward model (reproducible, no randomness).

    .venv/bin/python benchmarks/make_synthetic_cases.py [--check]

For each case below: the template's ``[impact]`` speeds and ``[solve.truth]`` are the truth. The script

1. builds the inverse problem of the template (placeholder rest, crush profiles of a fixed shape);
2. runs the forward chain (planar impact -> separation -> trajectory to rest, the case's integration
   settings) at the truth and writes each vehicle's rest position and (continuous) heading, rounded to
   0.01 ft and 0.01 deg;
3. scales each vehicle's crush profile (its shape fixed) so that its CRASH3 energy (no energy
   correction: no pdof given) is its share of the impact's normal work of the approach period at the
   truth (the normal energy loss over 1 - e^2: the solve's pairing, docs/inverse.md), depths rounded
   to 0.01 in;
4. reloads the written file and checks both (rest to 0.006 ft / 0.006 deg, energy to 0.3 %).

``--check`` writes nothing: it checks the files on disk as step 4 does, and that they are what the
script writes but for a written number's last digit (a value within rounding of a half unit there
rounds either way under another machine's last bits of floating point).
"""

from __future__ import annotations

import math
import re
import string
import sys
import tomllib
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from invrecon.batch.synthetic import crush_scale, depth_list, rest_lines
from invrecon.case import parse_case
from invrecon.config import enable_float64
from invrecon.inverse import build_problem, predict
from invrecon.inverse.problem import approach_energy
from invrecon.units import FOOT, INCH, POUND_FORCE

enable_float64()

CASES = Path(__file__).resolve().parents[1] / "cases"

_ACCORD = """\
[[vehicles]]
id = "accord"
name = "1991 Honda Accord EX-R sedan"
mass = "99.01 slug"
yaw_inertia = "2000.00 ft*lbf*s^2"
cg_to_front_axle = "42.0 in"
cg_to_rear_axle = "65.0 in"
front_track = "58.10 in"
rear_track = "58.30 in"
cg_height = "21.13 in"
length = "184.8 in"
width = "67.3 in"
cg_to_front = "80.0 in"
roll_couple_distribution = 0.66
tires = { cornering_stiffness = "13000 lbf/rad", longitudinal_stiffness = "10000 lbf" }
"""

_CROWN_VICTORIA = """\
[[vehicles]]
id = "crown_victoria"
name = "2005 Ford Crown Victoria"
mass = "126.10 slug"
yaw_inertia = "2970.59 ft*lbf*s^2"
cg_to_front_axle = "51.6 in"
cg_to_rear_axle = "63.1 in"
front_track = "63.4 in"
rear_track = "65.3 in"
cg_height = "22.0 in"
length = "212.0 in"
width = "78.2 in"
cg_to_front = "91.6 in"
tires = { cornering_stiffness = "14000 lbf/rad", longitudinal_stiffness = "11000 lbf" }
"""

_VEHICLE_NOTE = """\
# Vehicles: the 1991 Honda Accord EX-R of SAE 2020-01-0639 (Appendix A/C: mass, yaw inertia, axle
# positions, tracks, CG height, dimensions) and the 2005 Ford Crown Victoria (Ford Motor Company, 2005
# Crown Victoria specifications: wheelbase 114.7 in, length 212.0 in, width 78.2 in, front/rear track
# 63.4/65.3 in, curb weight 4057 lb = 126.10 slug; yaw inertia as in the intersection case), as in
# cases/intersection_honda_crownvic.toml. Crush stiffness: CRASH3 categories 3 (Accord, wheelbase
# 107 in) and 4 (Crown Victoria, 114.7 in), Day and Hargens, SAE 870045, Table 1.
"""

_REFERENCES = """\
references = [
  "SAE 2020-01-0639, Appendix A and C (the Honda Accord's data)",
  "Ford Motor Company, 2005 Crown Victoria specifications (wheelbase, length, width, tracks, curb weight)",
  "Day and Hargens, SAE 870045, Table 1 (CRASH3 stiffness categories 3 and 4)",
  "benchmarks/make_synthetic_cases.py (how the evidence was made)",
]
"""

_SOLVE = """\
[solve]
unknowns = ["speed.accord", "speed.crown_victoria", "restitution", "impulse_ratio_fraction", "friction"]
surface = "asphalt_dry"              # friction prior 0.70 +- 0.05 (priors/friction.csv)
crush_energy_sd = 0.15               # CRASH3 energy of the profiles, 15 % (stiffness, measurement)
starts = 1                           # the main start only (keeps the tests fast)
# restitution and impulse_ratio_fraction: the default priors of priors/impact.csv (0.10 +- 0.07,
# 0.90 +- 0.10); the truth is at the prior centres, so that the Laplace intervals' coverage can be
# checked against simulated noise (tests/test_solve_synthetic.py).
"""

_HOW = """\
# How the evidence was made (benchmarks/make_synthetic_cases.py, deterministic):
# - rest positions and headings: invrecon's forward simulation (planar impact -> separation ->
#   trajectory to rest, default integration settings) at the truth of [solve.truth], rounded to
#   0.01 ft and 0.01 deg; headings continuous. Their sds are the defaults (0.15 m, 0.15 m, 2 deg);
# - crush profiles: made-up shapes, scaled so that their CRASH3 energies (no energy correction: no
#   pdof given) add up to the impact's normal work to maximum crush at the truth (its normal energy
#   loss over 1 - e^2),
#   $split; depths to 0.01 in.
# Axes are SAE: x east, y south (z down); headings clockwise seen from above.
"""

REAR_END = dict(
    path=CASES / "synthetic_offset_rear_end.toml",
    shares={"accord": 0.45, "crown_victoria": 0.55},
    text=string.Template(
        "# Synthetic offset rear-end: a 2005 Ford Crown Victoria (2) at 55 mph strikes the rear\n"
        "# of a 1991 Honda Accord (1) travelling at 20 mph in the same direction (east), the centre lines\n"
        "# 3 ft apart:\n"
        "# the Ford's front, 1.5 ft left of its centre line, on the Accord's rear, 1.5 ft right of its own.\n"
        "# Truth: e = 0.10, mu/mu0 = 0.90, friction 0.70 (the prior centres). After the impact both drivers\n"
        "# brake to a stop: all four wheels of each car locked (assumed).\n"
        "#\n" + _HOW + "#\n" + _VEHICLE_NOTE + "schema = 1\n"
        'name = "Synthetic offset rear-end: Ford Crown Victoria (55 mph) into Honda Accord (20 mph)"\n'
        'description = """\n'
        "Offset rear-end at 35 mph closing speed, same heading, reconstructed from both vehicles' rest\n"
        "positions and headings and their crush profiles. Synthetic evidence from invrecon's own forward\n"
        'model at the truth recorded in [solve.truth]."""\n' + _REFERENCES + "\n"
        "[scene]\nfriction = 0.70\n\n" + _ACCORD + "\n"
        "[vehicles.wheels]                    # driver braking after the impact (assumed)\n"
        'lf = { condition = "locked" }\nrf = { condition = "locked" }\n'
        'lr = { condition = "locked" }\nrr = { condition = "locked" }\n\n'
        "[vehicles.rest]\n$rest_accord\n"
        "[vehicles.crush]                     # rear, offset to the right; C1 at the left end\n"
        'side = "rear"\nwidth = "44 in"\noffset = "10 in"                     # right of the centre line\n'
        "depths = [$crush_accord]\n"
        'class = "crash3:3"\n\n' + _CROWN_VICTORIA + "\n"
        "[vehicles.wheels]                    # braking before and after the impact (assumed)\n"
        'lf = { condition = "locked" }\nrf = { condition = "locked" }\n'
        'lr = { condition = "locked" }\nrr = { condition = "locked" }\n\n'
        "[vehicles.rest]\n$rest_crown_victoria\n"
        "[vehicles.crush]                     # front, offset to the left; C1 at the left end\n"
        'side = "front"\nwidth = "44 in"\noffset = "-10 in"\n'
        "depths = [$crush_crown_victoria]\n"
        'class = "crash3:4"\n\n'
        "[impact]\n"
        "# The contact normal points east, from the Ford (behind) into the Accord; the crush plane runs\n"
        "# north-south, across the Accord's rear.\n"
        'crush_plane_angle = "0 deg"\nrestitution = 0.10\nimpulse_ratio_fraction = 0.90\n\n'
        "[[impact.vehicles]]\n"
        'id = "accord"\n'
        "# The rear face (104.8 in behind the CG), 1.5 ft right of the centre line.\n"
        'impact_centre = ["-8.733 ft", "1.5 ft"]\nheading = "0 deg"\nspeed = "20 mph"\n\n'
        "[[impact.vehicles]]\n"
        'id = "crown_victoria"\n'
        "# The front face (91.6 in ahead of the CG), 1.5 ft left of the centre line.\n"
        'impact_centre = ["7.633 ft", "-1.5 ft"]\nheading = "0 deg"\nspeed = "55 mph"\n\n' + _SOLVE + "\n"
        '[[solve.vehicles]]\nid = "accord"\nx = "0 ft"\ny = "0 ft"\n\n'
        "[[solve.vehicles]]\n"
        'id = "crown_victoria"\n'
        'x = "-16.366 ft"                     # its impact centre on the Accord\'s: (-8.733 ft, 1.5 ft)\n'
        'y = "3.0 ft"\n\n'
        "[solve.truth]\n"
        '"speed.accord" = "20 mph"\n"speed.crown_victoria" = "55 mph"\n'
        "restitution = 0.10\nimpulse_ratio_fraction = 0.90\nfriction = 0.70\n"
    ),
)

OBLIQUE = dict(
    path=CASES / "synthetic_oblique_front_to_side.toml",
    shares={"accord": 0.50, "crown_victoria": 0.50},
    text=string.Template(
        "# Synthetic oblique front-to-side: a 2005 Ford Crown Victoria (2) at 45 mph, heading\n"
        "# 60 deg (south-east), strikes the left side of a 1991 Honda Accord (1) heading east at 30 mph,\n"
        "# ahead of the Accord's CG: the approach directions are 60 deg apart. \n"
        "# Truth: e = 0.10, mu/mu0 = 0.90, friction 0.70 (the prior centres). Post-impact wheels: the\n"
        "# Accord's are those of SAE 2020-01-0639's spin-out (left rear locked); the Ford's right front\n"
        "# locked against the crushed structure (assumed).\n"
        "#\n" + _HOW + "#\n" + _VEHICLE_NOTE + "schema = 1\n"
        'name = "Synthetic oblique front-to-side: Ford Crown Victoria (45 mph) into Honda Accord (30 mph)"\n'
        'description = """\n'
        "Oblique (60 deg) front-to-side collision, reconstructed from both vehicles' rest positions and\n"
        "headings and their crush profiles. Synthetic evidence from invrecon's own forward model at the\n"
        'truth recorded in [solve.truth]."""\n' + _REFERENCES + "\n"
        "[scene]\nfriction = 0.70\n\n" + _ACCORD + "\n"
        "[vehicles.wheels]                    # SAE 2020-01-0639 nominal spin-out (EDSMAC4 brake table)\n"
        'lf = { condition = "rolling", drag = 0.10047 }\nrf = { condition = "rolling", drag = 0.10047 }\n'
        'lr = { condition = "locked" }\nrr = { condition = "rolling", drag = 0.006956 }\n\n'
        "[vehicles.rest]\n$rest_accord\n"
        "[vehicles.crush]                     # left side, 24 in ahead of the CG; C1 at the front end\n"
        'side = "left"\nwidth = "60 in"\noffset = "24 in"\n'
        "depths = [$crush_accord]\n"
        'class = "crash3:3"\n\n' + _CROWN_VICTORIA + "\n"
        "[vehicles.wheels]\n"
        'lf = { condition = "rolling", drag = 0.05 }\nrf = { condition = "locked" }\n'
        'lr = { condition = "rolling", drag = 0.02 }\nrr = { condition = "rolling", drag = 0.02 }\n\n'
        "[vehicles.rest]\n$rest_crown_victoria\n"
        "[vehicles.crush]                     # front, C1 at the left end\n"
        'side = "front"\nwidth = "60 in"\noffset = "0 in"\n'
        "depths = [$crush_crown_victoria]\n"
        'class = "crash3:4"\n\n'
        "[impact]\n"
        "# The contact normal points south, from the Ford into the Accord's left side; the crush plane runs\n"
        "# east-west, along the Accord's side.\n"
        'crush_plane_angle = "90 deg"\nrestitution = 0.10\nimpulse_ratio_fraction = 0.90\n\n'
        "[[impact.vehicles]]\n"
        'id = "accord"\n'
        "# On the left side (33.65 in from the centre line), 2 ft ahead of the CG.\n"
        'impact_centre = ["2.0 ft", "-2.804 ft"]\nheading = "0 deg"\nspeed = "30 mph"\n\n'
        "[[impact.vehicles]]\n"
        'id = "crown_victoria"\n'
        "# The middle of the front face (91.6 in ahead of the CG).\n"
        'impact_centre = ["7.633 ft", "0 ft"]\nheading = "60 deg"\nspeed = "45 mph"\n\n' + _SOLVE + "\n"
        '[[solve.vehicles]]\nid = "accord"\nx = "0 ft"\ny = "0 ft"\n\n'
        "[[solve.vehicles]]\n"
        'id = "crown_victoria"\n'
        "# Its impact centre on the Accord's, (2.0 ft, -2.804 ft), less 7.633 ft along 60 deg.\n"
        'x = "-1.817 ft"\ny = "-9.415 ft"\n\n'
        "[solve.truth]\n"
        '"speed.accord" = "30 mph"\n"speed.crown_victoria" = "45 mph"\n'
        "restitution = 0.10\nimpulse_ratio_fraction = 0.90\nfriction = 0.70\n"
    ),
)

SHAPES = {
    "synthetic_offset_rear_end.toml": {
        "accord": [0.45, 0.8, 1.0, 0.95, 0.75, 0.5],
        "crown_victoria": [0.5, 0.75, 0.95, 1.0, 0.8, 0.45],
    },
    "synthetic_oblique_front_to_side.toml": {
        "accord": [0.25, 0.65, 1.0, 0.95, 0.6, 0.2],
        "crown_victoria": [0.35, 0.8, 1.0, 0.9, 0.6, 0.3],
    },
}


def _fill(spec, rest, crush, normal=0.0) -> str:
    split = f"{normal / (FOOT * POUND_FORCE):,.0f} ft*lb, " + ", ".join(
        f"{round(100 * s)} % in the {vid.replace('_', ' ')}" for vid, s in spec["shares"].items()
    )
    text = spec["text"].substitute(
        rest_accord=rest["accord"],
        rest_crown_victoria=rest["crown_victoria"],
        crush_accord=crush["accord"],
        crush_crown_victoria=crush["crown_victoria"],
        split=split,
    )
    return text


def make(spec) -> str:
    """The case file's text for one template."""
    name = spec["path"].name
    shapes = SHAPES[name]
    placeholder_rest = {vid: rest_lines(0.0, 0.0, 0.0) for vid in shapes}
    placeholder_crush = {vid: depth_list([10.0 * s for s in shape]) for vid, shape in shapes.items()}
    data = tomllib.loads(_fill(spec, placeholder_rest, placeholder_crush))
    problem = build_problem(parse_case(data, name))
    prediction = predict(problem.structure, problem.known, problem.truth())
    if not bool(np.all(np.asarray(prediction.stopped))):
        raise RuntimeError(f"{name}: a vehicle does not stop within simulation.max_time")
    normal = float(approach_energy(prediction.impact, prediction.restitution))
    rest, crush = {}, {}
    for i, vid in enumerate(problem.vehicle_ids):
        x, y, heading = (float(v) for v in prediction.rest[i])
        rest[vid] = rest_lines(x, y, heading)
        profile = problem.case.vehicle(vid).crush
        shape = np.asarray(shapes[vid]) * INCH
        scale = crush_scale(shape, profile.width, *profile.coefficients(), spec["shares"][vid] * normal)
        crush[vid] = depth_list([scale * s for s in shapes[vid]])
    return _fill(spec, rest, crush, normal)


def check(text: str, name: str) -> None:
    """Reload a written case: its rest is the forward chain at the truth, its crush the approach work."""
    problem = build_problem(parse_case(tomllib.loads(text), name))
    prediction = predict(problem.structure, problem.known, problem.truth())
    difference = np.asarray(prediction.rest) - np.asarray(problem.evidence.rest)
    assert np.max(np.abs(difference[:, :2])) < 0.006 * FOOT, name
    assert np.max(np.abs(difference[:, 2])) < math.radians(0.006), name
    normal = float(approach_energy(prediction.impact, prediction.restitution))
    profiles = problem.evidence.crush_energy / problem.evidence.crush_correction
    assert abs(float(jnp.sum(profiles)) / normal - 1.0) < 3e-3, name


NUMBER = re.compile(r"-?\d+(?:\.(\d+))?")


def same_but_last_digits(written: str, expected: str) -> bool:
    """Whether two texts are the same but for numbers that differ by at most one unit of the last
    digit written."""
    numbers = [list(NUMBER.finditer(text)) for text in (written, expected)]
    if NUMBER.split(written)[::2] != NUMBER.split(expected)[::2] or len(numbers[0]) != len(numbers[1]):
        return False
    for a, b in zip(*numbers, strict=True):
        unit = 10.0 ** -len(b.group(1) or "")
        if len(a.group(1) or "") != len(b.group(1) or "") or abs(float(a[0]) - float(b[0])) > 1.5 * unit:
            return False
    return True


def main(argv: list[str]) -> int:
    only_check = "--check" in argv
    status = 0
    for spec in (REAR_END, OBLIQUE):
        text = make(spec)
        check(text, spec["path"].name)
        if only_check:
            written = spec["path"].read_text(encoding="utf-8")
            check(written, spec["path"].name)
            if not same_but_last_digits(written, text):
                print(f"{spec['path'].name}: differs from what the script writes")
                status = 1
        else:
            spec["path"].write_text(text, encoding="utf-8")
            print(f"wrote {spec['path']}")
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
