<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <vTypeDistribution id="drivers">
        <vType id="drv0" vClass="passenger" probability="0.125000" sigma="0.4223" tau="1.5970" accel="2.3722" decel="4.1688" speedFactor="1.1063" impatience="0.5238" jmTimegapMinor="0.4723" jmStopSignWait="1.4405" lcCooperative="1.0000" lcSigma="0.3243" latAlignment="0.8440" maxSpeedLat="0.5068" minGapLat="0.7178"/>
        <vType id="drv1" vClass="passenger" probability="0.125000" sigma="0.5990" tau="1.4981" accel="2.8039" decel="4.8112" speedFactor="0.8741" impatience="0.2256" jmTimegapMinor="1.1584" jmStopSignWait="1.1273" lcCooperative="1.0000" lcSigma="0.4890" latAlignment="0.3197" maxSpeedLat="0.9901" minGapLat="0.7698"/>
        <vType id="drv2" vClass="passenger" probability="0.125000" sigma="0.3713" tau="1.3240" accel="2.9447" decel="4.0050" speedFactor="0.8148" impatience="0.4919" jmTimegapMinor="0.4552" jmStopSignWait="1.3663" lcCooperative="1.0000" lcSigma="0.5169" latAlignment="0.0082" maxSpeedLat="0.8797" minGapLat="0.6231"/>
        <vType id="drv3" vClass="passenger" probability="0.125000" sigma="0.4969" tau="1.5002" accel="2.2591" decel="4.1644" speedFactor="1.0511" impatience="0.5688" jmTimegapMinor="1.2146" jmStopSignWait="0.8019" lcCooperative="1.0000" lcSigma="0.2463" latAlignment="0.6787" maxSpeedLat="0.9409" minGapLat="0.7424"/>
        <vType id="drv4" vClass="passenger" probability="0.125000" sigma="0.4349" tau="1.1905" accel="2.9432" decel="4.3707" speedFactor="0.9098" impatience="0.4721" jmTimegapMinor="1.2521" jmStopSignWait="0.7367" lcCooperative="1.0000" lcSigma="0.2406" latAlignment="-1.3282" maxSpeedLat="0.5028" minGapLat="0.5510"/>
        <vType id="drv5" vClass="passenger" probability="0.125000" sigma="0.3261" tau="1.3461" accel="2.8130" decel="4.7520" speedFactor="0.9737" impatience="0.1655" jmTimegapMinor="1.5943" jmStopSignWait="0.5997" lcCooperative="1.0000" lcSigma="0.4435" latAlignment="0.5287" maxSpeedLat="0.9165" minGapLat="0.5479"/>
        <vType id="drv6" vClass="passenger" probability="0.125000" sigma="0.4919" tau="1.2218" accel="2.3986" decel="4.0385" speedFactor="0.9669" impatience="0.2500" jmTimegapMinor="1.0781" jmStopSignWait="1.2328" lcCooperative="1.0000" lcSigma="0.2101" latAlignment="-1.3048" maxSpeedLat="0.6266" minGapLat="0.5323"/>
        <vType id="drv7" vClass="passenger" probability="0.125000" sigma="0.3489" tau="1.2193" accel="2.9477" decel="4.2133" speedFactor="1.0752" impatience="0.5479" jmTimegapMinor="1.2795" jmStopSignWait="0.5913" lcCooperative="1.0000" lcSigma="0.2835" latAlignment="0.7120" maxSpeedLat="0.9258" minGapLat="0.5826"/>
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
