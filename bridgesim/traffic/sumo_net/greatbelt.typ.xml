<?xml version="1.0" encoding="UTF-8"?>
<!-- Motorway carriageway: two 3.75 m lanes per direction (parameters.LANE_WIDTH_M;
     layout in docs/architecture.md, "Traffic network").
     The speed here is only the network default; the run-time limit follows the wind rule
     and is set with edge.setMaxSpeed before the first step. -->
<types>
    <type id="motorway" numLanes="2" speed="36.11" width="3.75" priority="10" oneway="true"/>
</types>
