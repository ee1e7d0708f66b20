"""tether_viz: a capsule re-entering with a momentum-exchange tether as a hypersonic parachute.

>>> import tether_viz
>>> scenario = tether_viz.load_scenario("scenarios/paper_20km_1mm.toml")  # doctest: +SKIP
>>> result = tether_viz.simulate(scenario)                                 # doctest: +SKIP
>>> result.summary["peak_heat_flux_W_m2"]                                  # doctest: +SKIP
"""

__version__ = "0.1.0"

from tether_viz.result import Event, Result, Sample
from tether_viz.scenario import Scenario, ScenarioError, load_scenario
from tether_viz.simulate import simulate

__all__ = ["Event", "Result", "Sample", "Scenario", "ScenarioError", "__version__", "load_scenario", "simulate"]
