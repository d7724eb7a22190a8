<?xml version="1.0" encoding="UTF-8"?>

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="-2500.00,-2500.00,2500.00,2500.00" origBoundary="-2500.00,-2500.00,2500.00,2500.00" projParameter="!"/>

    <edge id=":c_0" function="internal">
        <lane id=":c_0_0" index="0" speed="6.51" length="9.03" shape="-8.00,13.60 -8.35,11.15 -9.40,9.40 -11.15,8.35 -13.60,8.00"/>
    </edge>
    <edge id=":c_1" function="internal">
        <lane id=":c_1_0" index="0" speed="13.89" length="27.20" shape="-8.00,13.60 -8.00,-13.60"/>
        <lane id=":c_1_1" index="1" speed="13.89" length="27.20" shape="-4.80,13.60 -4.80,-13.60"/>
        <lane id=":c_1_2" index="2" speed="13.89" length="27.20" shape="-1.60,13.60 -1.60,-13.60"/>
    </edge>
    <edge id=":c_4" function="internal">
        <lane id=":c_4_0" index="0" speed="10.36" length="24.51" shape="-1.60,13.60 -0.65,6.95 2.20,2.20 6.95,-0.65 13.60,-1.60"/>
    </edge>
    <edge id=":c_5" function="internal">
        <lane id=":c_5_0" index="0" speed="6.51" length="9.03" shape="13.60,8.00 11.15,8.35 9.40,9.40 8.35,11.15 8.00,13.60"/>
    </edge>
    <edge id=":c_6" function="internal">
        <lane id=":c_6_0" index="0" speed="13.89" length="27.20" shape="13.60,8.00 -13.60,8.00"/>
        <lane id=":c_6_1" index="1" speed="13.89" length="27.20" shape="13.60,4.80 -13.60,4.80"/>
        <lane id=":c_6_2" index="2" speed="13.89" length="27.20" shape="13.60,1.60 -13.60,1.60"/>
    </edge>
    <edge id=":c_9" function="internal">
        <lane id=":c_9_0" index="0" speed="10.36" length="24.51" shape="13.60,1.60 6.95,0.65 2.20,-2.20 -0.65,-6.95 -1.60,-13.60"/>
    </edge>
    <edge id=":c_10" function="internal">
        <lane id=":c_10_0" index="0" speed="6.51" length="9.03" shape="8.00,-13.60 8.35,-11.15 9.40,-9.40 11.15,-8.35 13.60,-8.00"/>
    </edge>
    <edge id=":c_11" function="internal">
        <lane id=":c_11_0" index="0" speed="13.89" length="27.20" shape="8.00,-13.60 8.00,13.60"/>
        <lane id=":c_11_1" index="1" speed="13.89" length="27.20" shape="4.80,-13.60 4.80,13.60"/>
        <lane id=":c_11_2" index="2" speed="13.89" length="27.20" shape="1.60,-13.60 1.60,13.60"/>
    </edge>
    <edge id=":c_14" function="internal">
        <lane id=":c_14_0" index="0" speed="10.36" length="24.51" shape="1.60,-13.60 0.65,-6.95 -2.20,-2.20 -6.95,0.65 -13.60,1.60"/>
    </edge>
    <edge id=":c_15" function="internal">
        <lane id=":c_15_0" index="0" speed="6.51" length="9.03" shape="-13.60,-8.00 -11.15,-8.35 -9.40,-9.40 -8.35,-11.15 -8.00,-13.60"/>
    </edge>
    <edge id=":c_16" function="internal">
        <lane id=":c_16_0" index="0" speed="13.89" length="27.20" shape="-13.60,-8.00 13.60,-8.00"/>
        <lane id=":c_16_1" index="1" speed="13.89" length="27.20" shape="-13.60,-4.80 13.60,-4.80"/>
        <lane id=":c_16_2" index="2" speed="13.89" length="27.20" shape="-13.60,-1.60 13.60,-1.60"/>
    </edge>
    <edge id=":c_19" function="internal">
        <lane id=":c_19_0" index="0" speed="10.36" length="24.51" shape="-13.60,-1.60 -6.95,-0.65 -2.20,2.20 0.65,6.95 1.60,13.60"/>
    </edge>

    <edge id="e_in" from="e" to="c" priority="2">
        <lane id="e_in_0" index="0" speed="13.89" length="2486.40" shape="2500.00,8.00 13.60,8.00"/>
        <lane id="e_in_1" index="1" speed="13.89" length="2486.40" shape="2500.00,4.80 13.60,4.80"/>
        <lane id="e_in_2" index="2" speed="13.89" length="2486.40" shape="2500.00,1.60 13.60,1.60"/>
    </edge>
    <edge id="e_out" from="c" to="e" priority="2">
        <lane id="e_out_0" index="0" speed="13.89" length="2486.40" shape="13.60,-8.00 2500.00,-8.00"/>
        <lane id="e_out_1" index="1" speed="13.89" length="2486.40" shape="13.60,-4.80 2500.00,-4.80"/>
        <lane id="e_out_2" index="2" speed="13.89" length="2486.40" shape="13.60,-1.60 2500.00,-1.60"/>
    </edge>
    <edge id="n_in" from="n" to="c" priority="1">
        <lane id="n_in_0" index="0" speed="13.89" length="2486.40" shape="-8.00,2500.00 -8.00,13.60"/>
        <lane id="n_in_1" index="1" speed="13.89" length="2486.40" shape="-4.80,2500.00 -4.80,13.60"/>
        <lane id="n_in_2" index="2" speed="13.89" length="2486.40" shape="-1.60,2500.00 -1.60,13.60"/>
    </edge>
    <edge id="n_out" from="c" to="n" priority="1">
        <lane id="n_out_0" index="0" speed="13.89" length="2486.40" shape="8.00,13.60 8.00,2500.00"/>
        <lane id="n_out_1" index="1" speed="13.89" length="2486.40" shape="4.80,13.60 4.80,2500.00"/>
        <lane id="n_out_2" index="2" speed="13.89" length="2486.40" shape="1.60,13.60 1.60,2500.00"/>
    </edge>
    <edge id="s_in" from="s" to="c" priority="1">
        <lane id="s_in_0" index="0" speed="13.89" length="2486.40" shape="8.00,-2500.00 8.00,-13.60"/>
        <lane id="s_in_1" index="1" speed="13.89" length="2486.40" shape="4.80,-2500.00 4.80,-13.60"/>
        <lane id="s_in_2" index="2" speed="13.89" length="2486.40" shape="1.60,-2500.00 1.60,-13.60"/>
    </edge>
    <edge id="s_out" from="c" to="s" priority="1">
        <lane id="s_out_0" index="0" speed="13.89" length="2486.40" shape="-8.00,-13.60 -8.00,-2500.00"/>
        <lane id="s_out_1" index="1" speed="13.89" length="2486.40" shape="-4.80,-13.60 -4.80,-2500.00"/>
        <lane id="s_out_2" index="2" speed="13.89" length="2486.40" shape="-1.60,-13.60 -1.60,-2500.00"/>
    </edge>
    <edge id="w_in" from="w" to="c" priority="2">
        <lane id="w_in_0" index="0" speed="13.89" length="2486.40" shape="-2500.00,-8.00 -13.60,-8.00"/>
        <lane id="w_in_1" index="1" speed="13.89" length="2486.40" shape="-2500.00,-4.80 -13.60,-4.80"/>
        <lane id="w_in_2" index="2" speed="13.89" length="2486.40" shape="-2500.00,-1.60 -13.60,-1.60"/>
    </edge>
    <edge id="w_out" from="c" to="w" priority="2">
        <lane id="w_out_0" index="0" speed="13.89" length="2486.40" shape="-13.60,8.00 -2500.00,8.00"/>
        <lane id="w_out_1" index="1" speed="13.89" length="2486.40" shape="-13.60,4.80 -2500.00,4.80"/>
        <lane id="w_out_2" index="2" speed="13.89" length="2486.40" shape="-13.60,1.60 -2500.00,1.60"/>
    </edge>

    <junction id="c" type="allway_stop" x="0.00" y="0.00" incLanes="n_in_0 n_in_1 n_in_2 e_in_0 e_in_1 e_in_2 s_in_0 s_in_1 s_in_2 w_in_0 w_in_1 w_in_2" intLanes=":c_0_0 :c_1_0 :c_1_1 :c_1_2 :c_4_0 :c_5_0 :c_6_0 :c_6_1 :c_6_2 :c_9_0 :c_10_0 :c_11_0 :c_11_1 :c_11_2 :c_14_0 :c_15_0 :c_16_0 :c_16_1 :c_16_2 :c_19_0" shape="-9.60,13.60 9.60,13.60 10.04,11.38 10.60,10.60 11.38,10.04 12.38,9.71 13.60,9.60 13.60,-9.60 11.38,-10.04 10.60,-10.60 10.04,-11.38 9.71,-12.38 9.60,-13.60 -9.60,-13.60 -10.04,-11.38 -10.60,-10.60 -11.38,-10.04 -12.38,-9.71 -13.60,-9.60 -13.60,9.60 -11.38,10.04 -10.60,10.60 -10.04,11.38 -9.71,12.38">
        <request index="0"  response="00000000000111000000" foes="00000000000111000000" cont="0"/>
        <request index="1"  response="11111100001111000000" foes="11111100001111000000" cont="0"/>
        <request index="2"  response="11111100001111000000" foes="11111100001111000000" cont="0"/>
        <request index="3"  response="11111100001111000000" foes="11111100001111000000" cont="0"/>
        <request index="4"  response="11110011101111000000" foes="11110011101111000000" cont="0"/>
        <request index="5"  response="00000011100000000000" foes="00000011100000000000" cont="0"/>
        <request index="6"  response="10000111100000011111" foes="10000111100000011111" cont="0"/>
        <request index="7"  response="10000111100000011111" foes="10000111100000011111" cont="0"/>
        <request index="8"  response="10000111100000011111" foes="10000111100000011111" cont="0"/>
        <request index="9"  response="01110111100000011110" foes="01110111100000011110" cont="0"/>
        <request index="10" response="01110000000000000000" foes="01110000000000000000" cont="0"/>
        <request index="11" response="11110000001111110000" foes="11110000001111110000" cont="0"/>
        <request index="12" response="11110000001111110000" foes="11110000001111110000" cont="0"/>
        <request index="13" response="11110000001111110000" foes="11110000001111110000" cont="0"/>
        <request index="14" response="11110000001111001110" foes="11110000001111001110" cont="0"/>
        <request index="15" response="00000000000000001110" foes="00000000000000001110" cont="0"/>
        <request index="16" response="00000111111000011110" foes="00000111111000011110" cont="0"/>
        <request index="17" response="00000111111000011110" foes="00000111111000011110" cont="0"/>
        <request index="18" response="00000111111000011110" foes="00000111111000011110" cont="0"/>
        <request index="19" response="00000111100111011110" foes="00000111100111011110" cont="0"/>
    </junction>
    <junction id="e" type="dead_end" x="2500.00" y="0.00" incLanes="e_out_0 e_out_1 e_out_2" intLanes="" shape="2500.00,0.00 2500.00,-9.60 2500.00,0.00"/>
    <junction id="n" type="dead_end" x="0.00" y="2500.00" incLanes="n_out_0 n_out_1 n_out_2" intLanes="" shape="0.00,2500.00 9.60,2500.00 0.00,2500.00"/>
    <junction id="s" type="dead_end" x="0.00" y="-2500.00" incLanes="s_out_0 s_out_1 s_out_2" intLanes="" shape="0.00,-2500.00 -9.60,-2500.00 0.00,-2500.00"/>
    <junction id="w" type="dead_end" x="-2500.00" y="0.00" incLanes="w_out_0 w_out_1 w_out_2" intLanes="" shape="-2500.00,0.00 -2500.00,9.60 -2500.00,0.00"/>

    <connection from="e_in" to="n_out" fromLane="0" toLane="0" via=":c_5_0" dir="r" state="w"/>
    <connection from="e_in" to="w_out" fromLane="0" toLane="0" via=":c_6_0" dir="s" state="w"/>
    <connection from="e_in" to="w_out" fromLane="1" toLane="1" via=":c_6_1" dir="s" state="w"/>
    <connection from="e_in" to="w_out" fromLane="2" toLane="2" via=":c_6_2" dir="s" state="w"/>
    <connection from="e_in" to="s_out" fromLane="2" toLane="2" via=":c_9_0" dir="l" state="w"/>
    <connection from="n_in" to="w_out" fromLane="0" toLane="0" via=":c_0_0" dir="r" state="w"/>
    <connection from="n_in" to="s_out" fromLane="0" toLane="0" via=":c_1_0" dir="s" state="w"/>
    <connection from="n_in" to="s_out" fromLane="1" toLane="1" via=":c_1_1" dir="s" state="w"/>
    <connection from="n_in" to="s_out" fromLane="2" toLane="2" via=":c_1_2" dir="s" state="w"/>
    <connection from="n_in" to="e_out" fromLane="2" toLane="2" via=":c_4_0" dir="l" state="w"/>
    <connection from="s_in" to="e_out" fromLane="0" toLane="0" via=":c_10_0" dir="r" state="w"/>
    <connection from="s_in" to="n_out" fromLane="0" toLane="0" via=":c_11_0" dir="s" state="w"/>
    <connection from="s_in" to="n_out" fromLane="1" toLane="1" via=":c_11_1" dir="s" state="w"/>
    <connection from="s_in" to="n_out" fromLane="2" toLane="2" via=":c_11_2" dir="s" state="w"/>
    <connection from="s_in" to="w_out" fromLane="2" toLane="2" via=":c_14_0" dir="l" state="w"/>
    <connection from="w_in" to="s_out" fromLane="0" toLane="0" via=":c_15_0" dir="r" state="w"/>
    <connection from="w_in" to="e_out" fromLane="0" toLane="0" via=":c_16_0" dir="s" state="w"/>
    <connection from="w_in" to="e_out" fromLane="1" toLane="1" via=":c_16_1" dir="s" state="w"/>
    <connection from="w_in" to="e_out" fromLane="2" toLane="2" via=":c_16_2" dir="s" state="w"/>
    <connection from="w_in" to="n_out" fromLane="2" toLane="2" via=":c_19_0" dir="l" state="w"/>

    <connection from=":c_0" to="w_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":c_1" to="s_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":c_1" to="s_out" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":c_1" to="s_out" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":c_4" to="e_out" fromLane="0" toLane="2" dir="l" state="M"/>
    <connection from=":c_5" to="n_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":c_6" to="w_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":c_6" to="w_out" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":c_6" to="w_out" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":c_9" to="s_out" fromLane="0" toLane="2" dir="l" state="M"/>
    <connection from=":c_10" to="e_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":c_11" to="n_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":c_11" to="n_out" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":c_11" to="n_out" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":c_14" to="w_out" fromLane="0" toLane="2" dir="l" state="M"/>
    <connection from=":c_15" to="s_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":c_16" to="e_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":c_16" to="e_out" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":c_16" to="e_out" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":c_19" to="n_out" fromLane="0" toLane="2" dir="l" state="M"/>

</net>
