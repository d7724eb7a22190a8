<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <vTypeDistribution id="drivers">
        <vType id="drv0" vClass="passenger" probability="0.125000" sigma="0.6915" tau="0.9689" accel="3.4708" decel="4.5916" speedFactor="1.2015" impatience="0.3129" jmTimegapMinor="1.0494" lcCooperative="0.5732" lcAssertive="1.8269" lcSigma="0.6998" latAlignment="-0.2674" maxSpeedLat="1.2846" minGapLat="0.4338"/>
        <vType id="drv1" vClass="passenger" probability="0.125000" sigma="0.7372" tau="0.7803" accel="3.5632" decel="5.2048" speedFactor="1.1421" impatience="0.6749" jmTimegapMinor="0.8417" lcCooperative="0.5992" lcAssertive="2.4405" lcSigma="0.3967" latAlignment="0.9034" maxSpeedLat="0.8698" minGapLat="0.3695"/>
        <vType id="drv2" vClass="passenger" probability="0.125000" sigma="0.5188" tau="0.9039" accel="2.8675" decel="4.9153" speedFactor="0.9072" impatience="0.5151" jmTimegapMinor="0.4339" lcCooperative="0.5554" lcAssertive="1.0895" lcSigma="0.5889" latAlignment="0.4055" maxSpeedLat="1.4995" minGapLat="0.4766"/>
        <vType id="drv3" vClass="passenger" probability="0.125000" sigma="0.5343" tau="0.8202" accel="3.3193" decel="5.8309" speedFactor="1.1021" impatience="0.4121" jmTimegapMinor="0.7462" lcCooperative="0.5855" lcAssertive="2.0728" lcSigma="0.7238" latAlignment="-0.0559" maxSpeedLat="1.0722" minGapLat="0.4020"/>
        <vType id="drv4" vClass="passenger" probability="0.125000" sigma="0.6799" tau="1.0257" accel="3.4326" decel="5.3991" speedFactor="0.8393" impatience="0.4377" jmTimegapMinor="1.1470" lcCooperative="0.4277" lcAssertive="1.3425" lcSigma="0.6044" latAlignment="-0.1827" maxSpeedLat="1.1011" minGapLat="0.3448"/>
        <vType id="drv5" vClass="passenger" probability="0.125000" sigma="0.7210" tau="1.0617" accel="2.8312" decel="5.0890" speedFactor="0.7973" impatience="0.3344" jmTimegapMinor="0.7522" lcCooperative="0.4842" lcAssertive="2.1520" lcSigma="0.5306" latAlignment="-0.0279" maxSpeedLat="1.2669" minGapLat="0.3874"/>
        <vType id="drv6" vClass="passenger" probability="0.125000" sigma="0.5009" tau="0.9219" accel="3.0125" decel="5.9024" speedFactor="1.1979" impatience="0.5596" jmTimegapMinor="0.4267" lcCooperative="0.3970" lcAssertive="2.3462" lcSigma="0.4009" latAlignment="-0.2341" maxSpeedLat="1.1029" minGapLat="0.3926"/>
        <vType id="drv7" vClass="passenger" probability="0.125000" sigma="0.5148" tau="0.9615" accel="3.4003" decel="5.9944" speedFactor="0.9361" impatience="0.7316" jmTimegapMinor="1.1870" lcCooperative="0.5914" lcAssertive="1.9838" lcSigma="0.3514" latAlignment="-0.9500" maxSpeedLat="1.3505" minGapLat="0.5274"/>
    </vTypeDistribution>
    <route id="main" edges="main_in main_out"/>
    <route id="ramp" edges="ramp_in main_out"/>
    <flow id="f_main" type="drivers" route="main" begin="0" end="900.0" period="exp(0.138889)" departLane="best" departSpeed="max"/>
    <flow id="f_ramp" type="drivers" route="ramp" begin="0" end="900.0" period="exp(0.138889)" departLane="best" departSpeed="max"/>
</routes>
