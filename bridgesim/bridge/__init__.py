"""The bridge and its wind: structure, modes, deck aerodynamics and turbulence.

- :mod:`.structure`: builds either structural model (``greatbelt`` or ``suspension``)
  behind one declared interface, cached by content;
- :mod:`.greatbelt`, :mod:`.suspension`: the deck-and-cable and the 3D cable models;
  :mod:`.fe`: the finite elements they share; :mod:`.modal`: the modal model they yield;
- :mod:`.aero`: the deck's quasi-steady and linearised aerodynamic forces;
- :mod:`.turbulence`: the turbulent wind field along the deck;
- :mod:`.buffeting`: the frequency-domain buffeting solver that checks the time domain.

Imports only the package's foundation (parameters, cache), never a layer above.
"""
