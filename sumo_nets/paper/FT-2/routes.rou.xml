<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <vTypeDistribution id="drivers">
        <vType id="drv0" vClass="passenger" probability="0.125000" sigma="0.4852" tau="1.1592" accel="2.7038" decel="4.4166" speedFactor="1.1495" impatience="0.1916" jmTimegapMinor="0.4519" jmStopSignWait="0.8145" lcCooperative="1.0000" lcSigma="0.3418" latAlignment="0.2080" maxSpeedLat="0.5881" minGapLat="0.4544"/>
        <vType id="drv1" vClass="passenger" probability="0.125000" sigma="0.4134" tau="1.2794" accel="2.7871" decel="4.1827" speedFactor="1.0451" impatience="0.1134" jmTimegapMinor="1.4506" jmStopSignWait="1.4413" lcCooperative="1.0000" lcSigma="0.3296" latAlignment="-0.5588" maxSpeedLat="0.7261" minGapLat="0.5764"/>
        <vType id="drv2" vClass="passenger" probability="0.125000" sigma="0.3474" tau="1.4274" accel="2.2725" decel="4.7577" speedFactor="1.0051" impatience="0.2308" jmTimegapMinor="0.6495" jmStopSignWait="1.4852" lcCooperative="1.0000" lcSigma="0.3809" latAlignment="-1.0763" maxSpeedLat="0.8526" minGapLat="0.7052"/>
        <vType id="drv3" vClass="passenger" probability="0.125000" sigma="0.4718" tau="1.5260" accel="2.3577" decel="4.3403" speedFactor="1.0303" impatience="0.3995" jmTimegapMinor="1.5329" jmStopSignWait="0.7978" lcCooperative="1.0000" lcSigma="0.2061" latAlignment="0.8729" maxSpeedLat="0.5145" minGapLat="0.4637"/>
        <vType id="drv4" vClass="passenger" probability="0.125000" sigma="0.4685" tau="1.2084" accel="2.5950" decel="4.6504" speedFactor="1.0565" impatience="0.1186" jmTimegapMinor="1.1679" jmStopSignWait="0.5806" lcCooperative="1.0000" lcSigma="0.5257" latAlignment="0.3729" maxSpeedLat="0.5745" minGapLat="0.4745"/>
        <vType id="drv5" vClass="passenger" probability="0.125000" sigma="0.5704" tau="1.2510" accel="2.5818" decel="4.1557" speedFactor="0.9530" impatience="0.1794" jmTimegapMinor="0.6908" jmStopSignWait="0.8475" lcCooperative="1.0000" lcSigma="0.4554" latAlignment="-0.4511" maxSpeedLat="0.7947" minGapLat="0.6344"/>
        <vType id="drv6" vClass="passenger" probability="0.125000" sigma="0.4606" tau="1.5090" accel="2.4290" decel="4.0701" speedFactor="1.0802" impatience="0.1858" jmTimegapMinor="1.3174" jmStopSignWait="0.9524" lcCooperative="1.0000" lcSigma="0.2177" latAlignment="0.3022" maxSpeedLat="0.9478" minGapLat="0.5319"/>
        <vType id="drv7" vClass="passenger" probability="0.125000" sigma="0.5465" tau="1.5027" accel="2.8195" decel="4.5713" speedFactor="0.9867" impatience="0.3634" jmTimegapMinor="0.7752" jmStopSignWait="1.4104" lcCooperative="1.0000" lcSigma="0.3281" latAlignment="-0.2564" maxSpeedLat="0.7583" minGapLat="0.7453"/>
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
