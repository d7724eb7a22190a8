<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <vTypeDistribution id="drivers">
        <vType id="drv0" vClass="passenger" probability="0.125000" sigma="0.4223" tau="1.5970" accel="2.3722" decel="4.1688" speedFactor="1.1063" impatience="0.5238" jmTimegapMinor="0.4723" jmStopSignWait="1.4405" lcCooperative="1.0000"/>
        <vType id="drv1" vClass="passenger" probability="0.125000" sigma="0.3932" tau="1.5272" accel="2.2109" decel="4.7944" speedFactor="1.1881" impatience="0.5151" jmTimegapMinor="1.3059" jmStopSignWait="1.3112" lcCooperative="1.0000"/>
        <vType id="drv2" vClass="passenger" probability="0.125000" sigma="0.3177" tau="1.1507" accel="2.7056" decel="4.6273" speedFactor="1.0711" impatience="0.4244" jmTimegapMinor="1.5763" jmStopSignWait="1.4245" lcCooperative="1.0000"/>
        <vType id="drv3" vClass="passenger" probability="0.125000" sigma="0.3713" tau="1.3240" accel="2.9447" decel="4.0050" speedFactor="0.8148" impatience="0.4919" jmTimegapMinor="0.4552" jmStopSignWait="1.3663" lcCooperative="1.0000"/>
        <vType id="drv4" vClass="passenger" probability="0.125000" sigma="0.5377" tau="1.3018" accel="2.8076" decel="4.5578" speedFactor="1.0633" impatience="0.5168" jmTimegapMinor="0.4887" jmStopSignWait="0.6644" lcCooperative="1.0000"/>
        <vType id="drv5" vClass="passenger" probability="0.125000" sigma="0.5136" tau="1.5626" accel="2.7431" decel="4.3019" speedFactor="0.9519" impatience="0.5897" jmTimegapMinor="1.4581" jmStopSignWait="1.3561" lcCooperative="1.0000"/>
        <vType id="drv6" vClass="passenger" probability="0.125000" sigma="0.4349" tau="1.1905" accel="2.9432" decel="4.3707" speedFactor="0.9098" impatience="0.4721" jmTimegapMinor="1.2521" jmStopSignWait="0.7367" lcCooperative="1.0000"/>
        <vType id="drv7" vClass="passenger" probability="0.125000" sigma="0.3304" tau="1.0137" accel="2.2045" decel="4.3776" speedFactor="0.7999" impatience="0.3884" jmTimegapMinor="1.3195" jmStopSignWait="1.2520" lcCooperative="1.0000"/>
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
