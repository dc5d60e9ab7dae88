"""The unloaded articulated truck as it is now and as earlier releases had it.

A scenario with ``mechanisms.unilateral_tyre_contact = False`` and the former parameter set
(``parameters.TRUCK_UNLOADED_BEFORE_AIR_SPRINGS``) reproduces earlier results bit for bit;
here both models are built from their scenarios and compared: static axle-group loads,
body bounce frequencies and the dynamic load coefficient at 80 km/h on a class B road.
Run from the repository root: ``python docs/examples/earlier_vehicles.py``.
"""

from bridgesim import parameters as P
from bridgesim.config import load_scenario
from bridgesim.vehicles.models import build
from bridgesim.vehicles.wheel_loads import dynamic_load_coefficient

now = load_scenario("scenarios/case1.toml")
earlier = load_scenario(
    "scenarios/case1.toml",
    overrides={
        "mechanisms": {"unilateral_tyre_contact": False},
        "vehicles": {"overrides": {"truck_unloaded": P.TRUCK_UNLOADED_BEFORE_AIR_SPRINGS}},
    },
)
models = {}
for label, scenario in (("now", now), ("earlier", earlier)):
    truck = build("truck_unloaded", scenario.vehicles.parameters("truck_unloaded"))
    models[label] = truck
    loads = truck.group_loads()
    bounce = [m["f_hz"] for m in truck.mode_table() if m["kind"] == "bounce"]
    dlc = dynamic_load_coefficient(truck, P.kmh_to_ms(80.0), "B")
    contact = "unilateral" if scenario.mechanisms.unilateral_tyre_contact else "bilateral"
    print(
        f"{label:8s} {contact} contact; steer {loads['steer']:.0f}, drive {loads['drive']:.0f}, "
        f"tridem {loads['tridem']:.0f} kg; bounce {bounce[0]:.2f} and {bounce[1]:.2f} Hz; "
        f"DLC at 80 km/h on class B: drive {dlc[2]:.3f}, first tridem axle {dlc[4]:.3f}"
    )
