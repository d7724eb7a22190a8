<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <vTypeDistribution id="drivers">
        <vType id="drv0" vClass="passenger" probability="0.125000" sigma="0.4249" tau="1.1847" accel="2.3918" decel="4.5133" speedFactor="0.9454" impatience="0.5086" jmTimegapMinor="1.1723" jmStopSignWait="0.7041" lcCooperative="1.0000" lcSigma="0.2945" latAlignment="-0.1774" maxSpeedLat="0.6788" minGapLat="0.5371"/>
        <vType id="drv1" vClass="passenger" probability="0.125000" sigma="0.4408" tau="1.0579" accel="2.5581" decel="4.0515" speedFactor="1.0013" impatience="0.2826" jmTimegapMinor="1.5181" jmStopSignWait="0.5286" lcCooperative="1.0000" lcSigma="0.4317" latAlignment="-0.3038" maxSpeedLat="0.5783" minGapLat="0.6089"/>
        <vType id="drv2" vClass="passenger" probability="0.125000" sigma="0.4430" tau="1.3845" accel="2.2861" decel="4.6335" speedFactor="1.0042" impatience="0.4937" jmTimegapMinor="1.1827" jmStopSignWait="1.2943" lcCooperative="1.0000" lcSigma="0.5461" latAlignment="0.1054" maxSpeedLat="0.6354" minGapLat="0.4714"/>
        <vType id="drv3" vClass="passenger" probability="0.125000" sigma="0.3924" tau="1.1681" accel="2.6010" decel="4.6086" speedFactor="1.1245" impatience="0.5450" jmTimegapMinor="1.0008" jmStopSignWait="0.9032" lcCooperative="1.0000" lcSigma="0.4571" latAlignment="-0.6100" maxSpeedLat="0.5207" minGapLat="0.5845"/>
        <vType id="drv4" vClass="passenger" probability="0.125000" sigma="0.5931" tau="1.2045" accel="2.8589" decel="4.3698" speedFactor="0.9781" impatience="0.1800" jmTimegapMinor="1.4142" jmStopSignWait="1.2886" lcCooperative="1.0000" lcSigma="0.4902" latAlignment="-0.3422" maxSpeedLat="0.5398" minGapLat="0.7139"/>
        <vType id="drv5" vClass="passenger" probability="0.125000" sigma="0.5889" tau="1.0909" accel="2.6898" decel="4.9392" speedFactor="0.9914" impatience="0.5523" jmTimegapMinor="0.4404" jmStopSignWait="1.1057" lcCooperative="1.0000" lcSigma="0.5477" latAlignment="-0.0939" maxSpeedLat="0.6670" minGapLat="0.7359"/>
        <vType id="drv6" vClass="passenger" probability="0.125000" sigma="0.5529" tau="1.4119" accel="2.6918" decel="4.1103" speedFactor="1.0531" impatience="0.4805" jmTimegapMinor="1.1108" jmStopSignWait="1.0485" lcCooperative="1.0000" lcSigma="0.5168" latAlignment="-0.8140" maxSpeedLat="0.5900" minGapLat="0.5430"/>
        <vType id="drv7" vClass="passenger" probability="0.125000" sigma="0.4897" tau="1.2055" accel="2.7215" decel="4.4663" speedFactor="1.0479" impatience="0.5419" jmTimegapMinor="1.4921" jmStopSignWait="1.4681" lcCooperative="1.0000" lcSigma="0.4006" latAlignment="-1.1695" maxSpeedLat="0.7584" minGapLat="0.4822"/>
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
