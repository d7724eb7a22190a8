<?xml version="1.0" encoding="UTF-8"?>

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="-200.00,-34.73,200.00,0.00" origBoundary="-200.00,-34.73,200.00,0.00" projParameter="!"/>

    <edge id=":j_0" function="internal">
        <lane id=":j_0_0" index="0" speed="22.35" length="21.42" shape="-19.35,-5.04 -14.67,-4.13 -8.81,-2.99 -2.94,-2.01 1.78,-1.60"/>
    </edge>
    <edge id=":j_1" function="internal">
        <lane id=":j_1_0" index="0" speed="22.35" length="21.43" shape="-19.65,-1.60 1.78,-1.60"/>
    </edge>

    <edge id="main_in" from="main0" to="j" priority="2">
        <lane id="main_in_0" index="0" speed="22.35" length="180.35" shape="-200.00,-1.60 -19.65,-1.60"/>
    </edge>
    <edge id="main_out" from="j" to="end" priority="2">
        <lane id="main_out_0" index="0" speed="22.35" length="198.22" shape="1.78,-1.60 200.00,-1.60"/>
    </edge>
    <edge id="ramp_in" from="ramp0" to="j" priority="1">
        <lane id="ramp_in_0" index="0" speed="22.35" length="180.07" shape="-196.68,-36.31 -19.35,-5.04"/>
    </edge>

    <junction id="end" type="dead_end" x="200.00" y="0.00" incLanes="main_out_0" intLanes="" shape="200.00,-3.20 200.00,0.00"/>
    <junction id="j" type="zipper" x="0.00" y="0.00" incLanes="ramp_in_0 main_in_0" intLanes=":j_0_0 :j_1_0" shape="1.78,0.00 1.78,-3.20 -2.71,-3.33 -6.01,-3.68 -8.70,-4.22 -11.39,-4.91 -14.65,-5.72 -19.07,-6.61 -19.62,-3.46 -19.65,-3.20 -19.65,0.00">
        <request index="0" response="10" foes="10" cont="0"/>
        <request index="1" response="01" foes="01" cont="0"/>
    </junction>
    <junction id="main0" type="dead_end" x="-200.00" y="0.00" incLanes="" intLanes="" shape="-200.00,0.00 -200.00,-3.20"/>
    <junction id="ramp0" type="dead_end" x="-196.96" y="-34.73" incLanes="" intLanes="" shape="-196.96,-34.73 -196.40,-37.88"/>

    <connection from="main_in" to="main_out" fromLane="0" toLane="0" via=":j_1_0" dir="s" state="Z"/>
    <connection from="ramp_in" to="main_out" fromLane="0" toLane="0" via=":j_0_0" dir="s" state="Z"/>

    <connection from=":j_0" to="main_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":j_1" to="main_out" fromLane="0" toLane="0" dir="s" state="M"/>

</net>
