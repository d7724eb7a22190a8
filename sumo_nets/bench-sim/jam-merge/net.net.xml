<?xml version="1.0" encoding="UTF-8"?>

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="-400.00,-103.53,300.00,0.00" origBoundary="-400.00,-103.53,300.00,0.00" projParameter="!"/>

    <edge id=":j_0" function="internal">
        <lane id=":j_0_0" index="0" speed="13.89" length="15.36" shape="-12.98,-5.13 -9.31,-4.04 -5.59,-2.88 -1.84,-1.97 1.92,-1.60"/>
    </edge>
    <edge id=":j_1" function="internal">
        <lane id=":j_1_0" index="0" speed="13.89" length="15.36" shape="-13.44,-1.60 1.92,-1.60"/>
    </edge>

    <edge id="main_in" from="main0" to="j" priority="2">
        <lane id="main_in_0" index="0" speed="13.89" length="386.56" shape="-400.00,-1.60 -13.44,-1.60"/>
    </edge>
    <edge id="main_out" from="j" to="end" priority="2">
        <lane id="main_out_0" index="0" speed="13.89" length="298.08" shape="1.92,-1.60 300.00,-1.60"/>
    </edge>
    <edge id="ramp_in" from="ramp0" to="j" priority="1">
        <lane id="ramp_in_0" index="0" speed="13.89" length="386.14" shape="-385.96,-105.08 -12.98,-5.13"/>
    </edge>

    <junction id="end" type="dead_end" x="300.00" y="0.00" incLanes="main_out_0" intLanes="" shape="300.00,-3.20 300.00,0.00"/>
    <junction id="j" type="zipper" x="0.00" y="0.00" incLanes="ramp_in_0 main_in_0" intLanes=":j_0_0 :j_1_0" shape="1.92,0.00 1.92,-3.20 -1.24,-3.32 -3.55,-3.67 -5.42,-4.22 -7.27,-4.92 -9.51,-5.75 -12.56,-6.68 -13.39,-3.59 -13.44,-3.20 -13.44,0.00">
        <request index="0" response="10" foes="10" cont="0"/>
        <request index="1" response="01" foes="01" cont="0"/>
    </junction>
    <junction id="main0" type="dead_end" x="-400.00" y="0.00" incLanes="" intLanes="" shape="-400.00,0.00 -400.00,-3.20"/>
    <junction id="ramp0" type="dead_end" x="-386.37" y="-103.53" incLanes="" intLanes="" shape="-386.37,-103.53 -385.54,-106.62"/>

    <connection from="main_in" to="main_out" fromLane="0" toLane="0" via=":j_1_0" dir="s" state="Z"/>
    <connection from="ramp_in" to="main_out" fromLane="0" toLane="0" via=":j_0_0" dir="s" state="Z"/>

    <connection from=":j_0" to="main_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":j_1" to="main_out" fromLane="0" toLane="0" dir="s" state="M"/>

</net>
