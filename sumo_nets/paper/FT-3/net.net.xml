<?xml version="1.0" encoding="UTF-8"?>

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="-102.00,-102.00,91.28,102.00" origBoundary="-102.00,-102.00,91.28,102.00" projParameter="!"/>

    <edge id=":r0_0" function="internal">
        <lane id=":r0_0_0" index="0" speed="7.01" length="8.31" shape="29.46,6.16 28.00,5.75 26.29,6.08 24.35,7.15 22.17,8.96"/>
    </edge>
    <edge id=":r0_1" function="internal">
        <lane id=":r0_1_0" index="0" speed="7.01" length="8.31" shape="22.17,-8.96 24.35,-7.15 26.29,-6.08 28.00,-5.75 29.46,-6.16"/>
    </edge>
    <edge id=":r0_2" function="internal">
        <lane id=":r0_2_0" index="0" speed="9.38" length="20.68" shape="22.17,-8.96 25.71,-4.48 26.89,-0.00 25.71,4.48 22.17,8.96"/>
    </edge>
    <edge id=":r1_0" function="internal">
        <lane id=":r1_0_0" index="0" speed="6.50" length="9.00" shape="-1.60,29.20 -1.95,26.75 -2.99,25.00 -4.73,23.95 -7.16,23.60"/>
    </edge>
    <edge id=":r1_1" function="internal">
        <lane id=":r1_1_0" index="0" speed="6.50" length="9.00" shape="7.16,23.60 4.73,23.95 2.99,25.00 1.95,26.75 1.60,29.20"/>
    </edge>
    <edge id=":r1_2" function="internal">
        <lane id=":r1_2_0" index="0" speed="11.18" length="14.32" shape="7.16,23.60 -7.16,23.60"/>
    </edge>
    <edge id=":r2_0" function="internal">
        <lane id=":r2_0_0" index="0" speed="6.50" length="9.00" shape="-23.60,7.16 -23.95,4.73 -25.00,2.99 -26.75,1.95 -29.20,1.60"/>
    </edge>
    <edge id=":r2_1" function="internal">
        <lane id=":r2_1_0" index="0" speed="11.18" length="14.32" shape="-23.60,7.16 -23.60,-7.16"/>
    </edge>
    <edge id=":r2_2" function="internal">
        <lane id=":r2_2_0" index="0" speed="6.50" length="9.00" shape="-29.20,-1.60 -26.75,-1.95 -25.00,-2.99 -23.95,-4.73 -23.60,-7.16"/>
    </edge>
    <edge id=":r3_0" function="internal">
        <lane id=":r3_0_0" index="0" speed="6.50" length="9.00" shape="1.60,-29.20 1.95,-26.75 2.99,-25.00 4.73,-23.95 7.16,-23.60"/>
    </edge>
    <edge id=":r3_1" function="internal">
        <lane id=":r3_1_0" index="0" speed="6.50" length="9.00" shape="-7.16,-23.60 -4.73,-23.95 -2.99,-25.00 -1.95,-26.75 -1.60,-29.20"/>
    </edge>
    <edge id=":r3_2" function="internal">
        <lane id=":r3_2_0" index="0" speed="11.18" length="14.32" shape="-7.16,-23.60 7.16,-23.60"/>
    </edge>

    <edge id="in0" from="e0" to="r0" priority="1">
        <lane id="in0_0" index="0" speed="11.18" length="30.46" shape="55.84,21.39 29.46,6.16"/>
    </edge>
    <edge id="in1" from="x1" to="r1" priority="1">
        <lane id="in1_0" index="0" speed="11.18" length="72.80" shape="-1.60,102.00 -1.60,29.20"/>
    </edge>
    <edge id="in2" from="x2" to="r2" priority="1">
        <lane id="in2_0" index="0" speed="11.18" length="72.80" shape="-102.00,-1.60 -29.20,-1.60"/>
    </edge>
    <edge id="in3" from="x3" to="r3" priority="1">
        <lane id="in3_0" index="0" speed="11.18" length="72.80" shape="1.60,-102.00 1.60,-29.20"/>
    </edge>
    <edge id="out0" from="r0" to="x0" priority="1">
        <lane id="out0_0" index="0" speed="11.18" length="70.46" shape="29.46,-6.16 90.48,-41.39"/>
    </edge>
    <edge id="out1" from="r1" to="x1" priority="1">
        <lane id="out1_0" index="0" speed="11.18" length="72.80" shape="1.60,29.20 1.60,102.00"/>
    </edge>
    <edge id="out2" from="r2" to="x2" priority="1">
        <lane id="out2_0" index="0" speed="11.18" length="72.80" shape="-29.20,1.60 -102.00,1.60"/>
    </edge>
    <edge id="out3" from="r3" to="x3" priority="1">
        <lane id="out3_0" index="0" speed="11.18" length="72.80" shape="-1.60,-29.20 -1.60,-102.00"/>
    </edge>
    <edge id="ring0" from="r0" to="r1" priority="2" shape="22.00,0.00 22.00,6.91 20.26,8.56 19.46,10.27 18.51,11.89 17.42,13.43 16.21,14.88 14.88,16.21 13.43,17.42 11.89,18.51 10.27,19.46 8.56,20.26 6.91,22.00 0.00,22.00">
        <lane id="ring0_0" index="0" speed="11.18" length="21.50" shape="22.17,8.96 21.58,9.51 20.88,11.02 19.86,12.76 18.69,14.41 17.39,15.96 15.96,17.39 14.41,18.69 12.76,19.86 11.02,20.88 9.51,21.58 7.60,23.60 7.16,23.60"/>
    </edge>
    <edge id="ring1" from="r1" to="r2" priority="2" shape="0.00,22.00 -6.91,22.00 -8.56,20.26 -10.27,19.46 -11.89,18.51 -13.43,17.42 -14.88,16.21 -16.21,14.88 -17.42,13.43 -18.51,11.89 -19.46,10.27 -20.26,8.56 -22.00,6.91 -22.00,0.00">
        <lane id="ring1_0" index="0" speed="11.18" length="23.92" shape="-7.16,23.60 -7.60,23.60 -9.51,21.58 -11.02,20.88 -12.76,19.86 -14.41,18.69 -15.96,17.39 -17.39,15.96 -18.69,14.41 -19.86,12.76 -20.88,11.02 -21.58,9.51 -23.60,7.60 -23.60,7.16"/>
    </edge>
    <edge id="ring2" from="r2" to="r3" priority="2" shape="-22.00,0.00 -22.00,-6.91 -20.26,-8.56 -19.46,-10.27 -18.51,-11.89 -17.42,-13.43 -16.21,-14.88 -14.88,-16.21 -13.43,-17.42 -11.89,-18.51 -10.27,-19.46 -8.56,-20.26 -6.91,-22.00 0.00,-22.00">
        <lane id="ring2_0" index="0" speed="11.18" length="23.92" shape="-23.60,-7.16 -23.60,-7.60 -21.58,-9.51 -20.88,-11.02 -19.86,-12.76 -18.69,-14.41 -17.39,-15.96 -15.96,-17.39 -14.41,-18.69 -12.76,-19.86 -11.02,-20.88 -9.51,-21.58 -7.60,-23.60 -7.16,-23.60"/>
    </edge>
    <edge id="ring3" from="r3" to="r0" priority="2" shape="0.00,-22.00 6.91,-22.00 8.56,-20.26 10.27,-19.46 11.89,-18.51 13.43,-17.42 14.88,-16.21 16.21,-14.88 17.42,-13.43 18.51,-11.89 19.46,-10.27 20.26,-8.56 22.00,-6.91 22.00,0.00">
        <lane id="ring3_0" index="0" speed="11.18" length="21.50" shape="7.16,-23.60 7.60,-23.60 9.51,-21.58 11.02,-20.88 12.76,-19.86 14.41,-18.69 15.96,-17.39 17.39,-15.96 18.69,-14.41 19.86,-12.76 20.88,-11.02 21.58,-9.51 22.17,-8.96"/>
    </edge>

    <junction id="e0" type="dead_end" x="56.64" y="20.00" incLanes="" intLanes="" shape="56.64,20.00 55.04,22.77"/>
    <junction id="r0" type="priority_stop" x="22.00" y="0.00" incLanes="in0_0 ring3_0" intLanes=":r0_0_0 :r0_1_0 :r0_2_0" shape="20.16,8.77 24.29,9.15 25.98,7.83 26.74,7.46 27.44,7.29 28.08,7.32 28.66,7.54 30.26,4.77 27.97,3.18 26.59,1.59 26.13,-0.00 26.59,-1.59 27.97,-3.18 30.26,-4.77 28.66,-7.54 27.44,-7.29 26.74,-7.46 25.98,-7.83 25.16,-8.39 24.29,-9.15 20.16,-8.77 21.30,-5.85 21.98,-2.92 22.21,-0.00 21.98,2.92 21.30,5.85">
        <request index="0" response="100" foes="100" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="001" cont="0"/>
    </junction>
    <junction id="r1" type="priority_stop" x="0.00" y="22.00" incLanes="in1_0 ring0_0" intLanes=":r1_0_0 :r1_1_0 :r1_2_0" shape="-3.20,29.20 3.20,29.20 3.64,26.98 4.20,26.20 4.98,25.64 5.98,25.31 7.20,25.20 7.11,21.79 4.74,23.87 2.37,25.12 0.00,25.54 -2.37,25.12 -4.74,23.87 -7.11,21.79 -7.20,25.20 -4.98,25.64 -4.20,26.20 -3.64,26.98 -3.31,27.98">
        <request index="0" response="100" foes="100" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="001" cont="0"/>
    </junction>
    <junction id="r2" type="priority_stop" x="-22.00" y="0.00" incLanes="ring1_0 in2_0" intLanes=":r2_0_0 :r2_1_0 :r2_2_0" shape="-25.20,7.20 -21.79,7.11 -23.87,4.74 -25.12,2.37 -25.54,0.00 -25.12,-2.37 -23.87,-4.74 -21.79,-7.11 -25.20,-7.20 -25.64,-4.98 -26.20,-4.20 -26.98,-3.64 -27.98,-3.31 -29.20,-3.20 -29.20,3.20 -26.98,3.64 -26.20,4.20 -25.64,4.98 -25.31,5.98">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="100" cont="0"/>
        <request index="2" response="010" foes="010" cont="0"/>
    </junction>
    <junction id="r3" type="priority_stop" x="0.00" y="-22.00" incLanes="in3_0 ring2_0" intLanes=":r3_0_0 :r3_1_0 :r3_2_0" shape="7.11,-21.79 7.20,-25.20 4.98,-25.64 4.20,-26.20 3.64,-26.98 3.31,-27.98 3.20,-29.20 -3.20,-29.20 -3.64,-26.98 -4.20,-26.20 -4.98,-25.64 -5.98,-25.31 -7.20,-25.20 -7.11,-21.79 -4.74,-23.87 -2.37,-25.12 -0.00,-25.54 2.37,-25.12 4.74,-23.87">
        <request index="0" response="100" foes="100" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="001" cont="0"/>
    </junction>
    <junction id="x0" type="dead_end" x="91.28" y="-40.00" incLanes="out0_0" intLanes="" shape="89.68,-42.77 91.28,-40.00"/>
    <junction id="x1" type="dead_end" x="0.00" y="102.00" incLanes="out1_0" intLanes="" shape="0.00,102.00 3.20,102.00 0.00,102.00"/>
    <junction id="x2" type="dead_end" x="-102.00" y="0.00" incLanes="out2_0" intLanes="" shape="-102.00,0.00 -102.00,3.20 -102.00,0.00"/>
    <junction id="x3" type="dead_end" x="0.00" y="-102.00" incLanes="out3_0" intLanes="" shape="0.00,-102.00 -3.20,-102.00 0.00,-102.00"/>

    <connection from="in0" to="ring0" fromLane="0" toLane="0" via=":r0_0_0" dir="r" state="s"/>
    <connection from="in1" to="ring1" fromLane="0" toLane="0" via=":r1_0_0" dir="r" state="s"/>
    <connection from="in2" to="ring2" fromLane="0" toLane="0" via=":r2_2_0" dir="r" state="s"/>
    <connection from="in3" to="ring3" fromLane="0" toLane="0" via=":r3_0_0" dir="r" state="s"/>
    <connection from="ring0" to="out1" fromLane="0" toLane="0" via=":r1_1_0" dir="r" state="M"/>
    <connection from="ring0" to="ring1" fromLane="0" toLane="0" via=":r1_2_0" dir="s" state="M"/>
    <connection from="ring1" to="out2" fromLane="0" toLane="0" via=":r2_0_0" dir="r" state="M"/>
    <connection from="ring1" to="ring2" fromLane="0" toLane="0" via=":r2_1_0" dir="s" state="M"/>
    <connection from="ring2" to="out3" fromLane="0" toLane="0" via=":r3_1_0" dir="r" state="M"/>
    <connection from="ring2" to="ring3" fromLane="0" toLane="0" via=":r3_2_0" dir="s" state="M"/>
    <connection from="ring3" to="out0" fromLane="0" toLane="0" via=":r0_1_0" dir="r" state="M"/>
    <connection from="ring3" to="ring0" fromLane="0" toLane="0" via=":r0_2_0" dir="s" state="M"/>

    <connection from=":r0_0" to="ring0" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":r0_1" to="out0" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":r0_2" to="ring0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r1_0" to="ring1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":r1_1" to="out1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":r1_2" to="ring1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r2_0" to="out2" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":r2_1" to="ring2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r2_2" to="ring2" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":r3_0" to="ring3" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":r3_1" to="out3" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":r3_2" to="ring3" fromLane="0" toLane="0" dir="s" state="M"/>

    <roundabout nodes="r0 r1 r2 r3" edges="ring0 ring1 ring2 ring3"/>

</net>
