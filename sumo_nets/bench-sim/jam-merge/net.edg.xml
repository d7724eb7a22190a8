<?xml version="1.0" encoding="UTF-8"?>
<edges>
    <edge id="main_in" from="main0" to="j" numLanes="1" speed="13.889" priority="2"/>
    <edge id="ramp_in" from="ramp0" to="j" numLanes="1" speed="13.889" priority="1"/>
    <edge id="main_out" from="j" to="end" numLanes="1" speed="13.889" priority="2"/>
</edges>
