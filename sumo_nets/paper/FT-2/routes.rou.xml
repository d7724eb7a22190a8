<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <vTypeDistribution id="drivers">
        <vType id="drv0" vClass="passenger" probability="0.125000" sigma="0.4852" tau="1.1592" accel="2.7038" decel="4.4166" speedFactor="1.1495" impatience="0.1916" jmTimegapMinor="0.4519" jmStopSignWait="0.8145" lcCooperative="1.0000"/>
        <vType id="drv1" vClass="passenger" probability="0.125000" sigma="0.4064" tau="1.4620" accel="2.3409" decel="4.1359" speedFactor="0.9327" impatience="0.3328" jmTimegapMinor="1.2806" jmStopSignWait="0.6827" lcCooperative="1.0000"/>
        <vType id="drv2" vClass="passenger" probability="0.125000" sigma="0.5685" tau="1.0161" accel="2.9004" decel="4.9413" speedFactor="0.9789" impatience="0.2064" jmTimegapMinor="0.9427" jmStopSignWait="0.9411" lcCooperative="1.0000"/>
        <vType id="drv3" vClass="passenger" probability="0.125000" sigma="0.3474" tau="1.4274" accel="2.2725" decel="4.7577" speedFactor="1.0051" impatience="0.2308" jmTimegapMinor="0.6495" jmStopSignWait="1.4852" lcCooperative="1.0000"/>
        <vType id="drv4" vClass="passenger" probability="0.125000" sigma="0.4357" tau="1.0102" accel="2.7642" decel="4.7631" speedFactor="1.0139" impatience="0.5383" jmTimegapMinor="0.6365" jmStopSignWait="0.8403" lcCooperative="1.0000"/>
        <vType id="drv5" vClass="passenger" probability="0.125000" sigma="0.4920" tau="1.3595" accel="2.9553" decel="4.2978" speedFactor="0.8352" impatience="0.5477" jmTimegapMinor="0.4349" jmStopSignWait="0.6591" lcCooperative="1.0000"/>
        <vType id="drv6" vClass="passenger" probability="0.125000" sigma="0.4685" tau="1.2084" accel="2.5950" decel="4.6504" speedFactor="1.0565" impatience="0.1186" jmTimegapMinor="1.1679" jmStopSignWait="0.5806" lcCooperative="1.0000"/>
        <vType id="drv7" vClass="passenger" probability="0.125000" sigma="0.5443" tau="1.4502" accel="2.3192" decel="4.1862" speedFactor="1.0768" impatience="0.3091" jmTimegapMinor="0.9727" jmStopSignWait="0.6557" lcCooperative="1.0000"/>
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
