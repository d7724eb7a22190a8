<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <vTypeDistribution id="drivers">
        <vType id="drv0" vClass="passenger" probability="0.125000" sigma="0.4249" tau="1.1847" accel="2.3918" decel="4.5133" speedFactor="0.9454" impatience="0.5086" jmTimegapMinor="1.1723" jmStopSignWait="0.7041" lcCooperative="1.0000"/>
        <vType id="drv1" vClass="passenger" probability="0.125000" sigma="0.3709" tau="1.2335" accel="2.4861" decel="4.3427" speedFactor="0.9953" impatience="0.1482" jmTimegapMinor="0.9372" jmStopSignWait="0.5515" lcCooperative="1.0000"/>
        <vType id="drv2" vClass="passenger" probability="0.125000" sigma="0.4508" tau="1.2191" accel="2.9454" decel="4.0286" speedFactor="1.0262" impatience="0.1004" jmTimegapMinor="0.7412" jmStopSignWait="0.6313" lcCooperative="1.0000"/>
        <vType id="drv3" vClass="passenger" probability="0.125000" sigma="0.3470" tau="1.3133" accel="2.5813" decel="4.6409" speedFactor="0.9070" impatience="0.4167" jmTimegapMinor="1.1453" jmStopSignWait="1.4492" lcCooperative="1.0000"/>
        <vType id="drv4" vClass="passenger" probability="0.125000" sigma="0.5362" tau="1.3914" accel="2.8354" decel="4.8653" speedFactor="1.0153" impatience="0.2354" jmTimegapMinor="0.6142" jmStopSignWait="0.8082" lcCooperative="1.0000"/>
        <vType id="drv5" vClass="passenger" probability="0.125000" sigma="0.3841" tau="1.3007" accel="2.6869" decel="4.9630" speedFactor="1.0670" impatience="0.3503" jmTimegapMinor="0.8839" jmStopSignWait="1.1428" lcCooperative="1.0000"/>
        <vType id="drv6" vClass="passenger" probability="0.125000" sigma="0.3284" tau="1.0249" accel="2.5689" decel="4.9771" speedFactor="0.9374" impatience="0.5118" jmTimegapMinor="0.8437" jmStopSignWait="0.9126" lcCooperative="1.0000"/>
        <vType id="drv7" vClass="passenger" probability="0.125000" sigma="0.3480" tau="1.5071" accel="2.8309" decel="4.7256" speedFactor="0.9502" impatience="0.1398" jmTimegapMinor="1.3417" jmStopSignWait="1.4629" lcCooperative="1.0000"/>
    </vTypeDistribution>
    <route id="leg0_exit1" edges="in0 ring0 out1"/>
    <route id="leg0_exit2" edges="in0 ring0 ring1 out2"/>
    <route id="leg0_exit3" edges="in0 ring0 ring1 ring2 out3"/>
    <route id="leg1_exit1" edges="in1 ring1 out2"/>
    <route id="leg1_exit2" edges="in1 ring1 ring2 out3"/>
    <route id="leg1_exit3" edges="in1 ring1 ring2 ring3 out0"/>
    <route id="leg2_exit1" edges="in2 ring2 out3"/>
    <route id="leg2_exit2" edges="in2 ring2 ring3 out0"/>
    <route id="leg2_exit3" edges="in2 ring2 ring3 ring0 out1"/>
    <route id="leg3_exit1" edges="in3 ring3 out0"/>
    <route id="leg3_exit2" edges="in3 ring3 ring0 out1"/>
    <route id="leg3_exit3" edges="in3 ring3 ring0 ring1 out2"/>
    <flow id="f_leg0_exit1" type="drivers" route="leg0_exit1" begin="0" end="900.0" period="exp(0.027778)" departLane="best" departSpeed="max"/>
    <flow id="f_leg0_exit2" type="drivers" route="leg0_exit2" begin="0" end="900.0" period="exp(0.027778)" departLane="best" departSpeed="max"/>
    <flow id="f_leg0_exit3" type="drivers" route="leg0_exit3" begin="0" end="900.0" period="exp(0.027778)" departLane="best" departSpeed="max"/>
    <flow id="f_leg1_exit1" type="drivers" route="leg1_exit1" begin="0" end="900.0" period="exp(0.027778)" departLane="best" departSpeed="max"/>
    <flow id="f_leg1_exit2" type="drivers" route="leg1_exit2" begin="0" end="900.0" period="exp(0.027778)" departLane="best" departSpeed="max"/>
    <flow id="f_leg1_exit3" type="drivers" route="leg1_exit3" begin="0" end="900.0" period="exp(0.027778)" departLane="best" departSpeed="max"/>
    <flow id="f_leg2_exit1" type="drivers" route="leg2_exit1" begin="0" end="900.0" period="exp(0.027778)" departLane="best" departSpeed="max"/>
    <flow id="f_leg2_exit2" type="drivers" route="leg2_exit2" begin="0" end="900.0" period="exp(0.027778)" departLane="best" departSpeed="max"/>
    <flow id="f_leg2_exit3" type="drivers" route="leg2_exit3" begin="0" end="900.0" period="exp(0.027778)" departLane="best" departSpeed="max"/>
    <flow id="f_leg3_exit1" type="drivers" route="leg3_exit1" begin="0" end="900.0" period="exp(0.027778)" departLane="best" departSpeed="max"/>
    <flow id="f_leg3_exit2" type="drivers" route="leg3_exit2" begin="0" end="900.0" period="exp(0.027778)" departLane="best" departSpeed="max"/>
    <flow id="f_leg3_exit3" type="drivers" route="leg3_exit3" begin="0" end="900.0" period="exp(0.027778)" departLane="best" departSpeed="max"/>
</routes>
