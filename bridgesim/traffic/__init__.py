"""Microscopic traffic and its operation.

- :mod:`.sumo`: the SUMO network, demand and the libsumo session;
  :mod:`.frames`: the vehicles on the deck at one step, as arrays;
- :mod:`.operation`: wind-responsive speed limits and bans; :mod:`.traffic_states`: named
  traffic states (free flow to jam); :mod:`.traffic_aero`: vehicles in the deck's wind.

Imports the foundation, the scenario (:mod:`bridgesim.config`) and the layers below.
"""
