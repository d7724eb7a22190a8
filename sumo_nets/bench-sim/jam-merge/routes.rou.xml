<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <vTypeDistribution id="drivers">
        <vType id="drv0" vClass="passenger" probability="0.125000" sigma="0.5186" tau="1.1618"/>
        <vType id="drv1" vClass="passenger" probability="0.125000" sigma="0.5661" tau="1.3662"/>
        <vType id="drv2" vClass="passenger" probability="0.125000" sigma="0.4932" tau="1.2753"/>
        <vType id="drv3" vClass="passenger" probability="0.125000" sigma="0.4960" tau="1.2401"/>
        <vType id="drv4" vClass="passenger" probability="0.125000" sigma="0.3195" tau="1.0967"/>
        <vType id="drv5" vClass="passenger" probability="0.125000" sigma="0.3046" tau="0.9597"/>
        <vType id="drv6" vClass="passenger" probability="0.125000" sigma="0.5480" tau="0.9243"/>
        <vType id="drv7" vClass="passenger" probability="0.125000" sigma="0.3525" tau="1.0896"/>
    </vTypeDistribution>
    <route id="main" edges="main_in main_out"/>
    <route id="ramp" edges="ramp_in main_out"/>
    <flow id="f_main" type="drivers" route="main" begin="0" end="600.0" period="exp(0.388889)" departLane="best" departSpeed="max"/>
    <flow id="f_ramp" type="drivers" route="ramp" begin="0" end="600.0" period="exp(0.388889)" departLane="best" departSpeed="max"/>
</routes>
