"""Vehicles and the road under them.

- :mod:`.models`: the 3D multi-body vehicle models and their Newmark operators;
- :mod:`.roughness`: ISO 8608 road profiles; :mod:`.wheel_loads`: dynamic load
  coefficients and lift-off; :mod:`.vehicle_aero`: crosswind forces on vehicles;
  :mod:`.comfort`: ISO 2631 ride comfort.

Imports the package's foundation (parameters) only.
"""
