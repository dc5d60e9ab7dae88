"""The realisation's named steps by hand, with a recorder of one's own.

The recorder counts the vehicles on the main span at every traffic step and keeps the
largest midspan vertical acceleration; the steps are those ``run_realisation`` composes.
"""

import numpy as np

from bridgesim import parameters as P
from bridgesim.config import load_scenario
from bridgesim.studies.realisation import Recorder, build_run, integrate, prepare_inputs, sumo_traffic


class MainSpanTraffic(Recorder):
    """Vehicles with their front bumper on the main span, and peak midspan acceleration."""

    def start(self, run, n_steps):
        self.counts, self.peak_acc = [], 0.0
        self.h_mid = run.model.shapes([P.MIDSPAN_X_M])[0][0]  # vertical mode shapes at midspan

    def step(self, run, info):
        if info.t is None:  # still in the run-up
            return
        f = run.fleet
        x = f.x1[f.active]
        self.counts.append(int(np.count_nonzero((x > P.SPANS_M[0]) & (x < P.SPANS_M[0] + P.SPANS_M[1]))))
        self.peak_acc = max(self.peak_acc, abs(float(self.h_mid @ run.qdd)))


scenario = load_scenario("scenarios/smoke.toml", overrides={"duration_s": 10.0})
inputs = prepare_inputs(scenario, "T", 0)  # bridge, road, vehicles, seeds: no SUMO yet
traffic = sumo_traffic(inputs, threaded=False)  # SUMO with the realisation's own demand and seed
run = build_run(inputs, len(traffic.session.demand))
recorder = MainSpanTraffic()
try:
    integrate(run, traffic, inputs, [recorder])
finally:
    traffic.close()
counts = np.array(recorder.counts)
print(f"vehicles on the main span: mean {counts.mean():.1f}, max {counts.max()}")
print(f"largest midspan vertical acceleration {recorder.peak_acc:.4f} m/s^2")
