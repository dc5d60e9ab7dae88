<?xml version="1.0" encoding="UTF-8"?>
<!-- One carriageway per direction, each split in approach / bridge window / exit.
     Eastbound travels +x, westbound -x (docs/architecture.md, "Axes"). -->
<edges>
    <edge id="east_approach" from="west_origin" to="west_window"      type="motorway"/>
    <edge id="east_bridge"   from="west_window" to="east_window"      type="motorway"/>
    <edge id="east_exit"     from="east_window" to="east_destination" type="motorway"/>
    <edge id="west_approach" from="east_origin" to="east_window"      type="motorway"/>
    <edge id="west_bridge"   from="east_window" to="west_window"      type="motorway"/>
    <edge id="west_exit"     from="west_window" to="west_destination" type="motorway"/>
</edges>
