<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <vTypeDistribution id="drivers">
        <vType id="drv0" vClass="passenger" probability="0.125000" sigma="0.6915" tau="0.9689" accel="3.4708" decel="4.5916" speedFactor="1.2015" impatience="0.3129" jmTimegapMinor="1.0494" lcCooperative="0.5732" lcAssertive="1.8269"/>
        <vType id="drv1" vClass="passenger" probability="0.125000" sigma="0.7399" tau="0.7343" accel="3.2923" decel="5.1691" speedFactor="1.1206" impatience="0.4803" jmTimegapMinor="1.1706" lcCooperative="0.5349" lcAssertive="2.0882"/>
        <vType id="drv2" vClass="passenger" probability="0.125000" sigma="0.7250" tau="0.8760" accel="3.1983" decel="5.9405" speedFactor="0.9558" impatience="0.7518" jmTimegapMinor="0.4797" lcCooperative="0.4159" lcAssertive="1.0940"/>
        <vType id="drv3" vClass="passenger" probability="0.125000" sigma="0.6823" tau="0.7337" accel="2.8768" decel="4.8237" speedFactor="1.0335" impatience="0.3212" jmTimegapMinor="0.8087" lcCooperative="0.3298" lcAssertive="1.8667"/>
        <vType id="drv4" vClass="passenger" probability="0.125000" sigma="0.7125" tau="1.0997" accel="3.1888" decel="4.6716" speedFactor="1.0263" impatience="0.6596" jmTimegapMinor="1.1098" lcCooperative="0.6638" lcAssertive="1.3364"/>
        <vType id="drv5" vClass="passenger" probability="0.125000" sigma="0.6298" tau="0.8855" accel="3.3152" decel="5.7713" speedFactor="1.0378" impatience="0.4945" jmTimegapMinor="0.6720" lcCooperative="0.5998" lcAssertive="2.2770"/>
        <vType id="drv6" vClass="passenger" probability="0.125000" sigma="0.7498" tau="0.8997" accel="2.7430" decel="4.9132" speedFactor="1.4304" impatience="0.4277" jmTimegapMinor="0.5827" lcCooperative="0.6044" lcAssertive="1.6208"/>
        <vType id="drv7" vClass="passenger" probability="0.125000" sigma="0.6290" tau="0.6746" accel="3.3365" decel="5.8852" speedFactor="0.9294" impatience="0.4963" jmTimegapMinor="0.4212" lcCooperative="0.3344" lcAssertive="1.6603"/>
    </vTypeDistribution>
    <route id="main" edges="main_in main_out"/>
    <route id="ramp" edges="ramp_in main_out"/>
    <flow id="f_main" type="drivers" route="main" begin="0" end="900.0" period="exp(0.138889)" departLane="best" departSpeed="max"/>
    <flow id="f_ramp" type="drivers" route="ramp" begin="0" end="900.0" period="exp(0.138889)" departLane="best" departSpeed="max"/>
</routes>
