<?xml version="1.0" encoding="UTF-8"?>
<!-- Great Belt East Bridge road nodes, x east along the deck, y north (m).
     x = 0 and x = 2694 are the west and east anchor blocks (ends of the suspended deck).
     The window nodes at -200 and 2894 bound the "bridge" edges, so that the deck plus a
     200 m margin each side lies on one edge per direction. Departures are 1600 m before
     the window (1800 m before the deck) so that inserted traffic settles first; exits end
     300 m after the window, far enough that arrival has no effect inside it and short
     enough that SUMO does not simulate vehicles nobody reads. -->
<nodes>
    <node id="west_origin"      x="-1800.0" y="0.0" type="priority"/>
    <node id="west_destination" x="-500.0"  y="0.0" type="priority"/>
    <node id="west_window"      x="-200.0"  y="0.0" type="priority"/>
    <node id="east_window"      x="2894.0"  y="0.0" type="priority"/>
    <node id="east_destination" x="3194.0"  y="0.0" type="priority"/>
    <node id="east_origin"      x="4494.0"  y="0.0" type="priority"/>
</nodes>
