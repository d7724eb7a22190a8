<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <vTypeDistribution id="drivers">
        <vType id="drv0" vClass="passenger" probability="0.125000" sigma="0.4119" tau="1.2377"/>
        <vType id="drv1" vClass="passenger" probability="0.125000" sigma="0.5371" tau="1.2144"/>
        <vType id="drv2" vClass="passenger" probability="0.125000" sigma="0.3143" tau="1.2232"/>
        <vType id="drv3" vClass="passenger" probability="0.125000" sigma="0.5370" tau="1.2042"/>
        <vType id="drv4" vClass="passenger" probability="0.125000" sigma="0.5194" tau="0.9924"/>
        <vType id="drv5" vClass="passenger" probability="0.125000" sigma="0.4227" tau="1.2429"/>
        <vType id="drv6" vClass="passenger" probability="0.125000" sigma="0.5588" tau="0.9168"/>
        <vType id="drv7" vClass="passenger" probability="0.125000" sigma="0.5833" tau="1.2679"/>
    </vTypeDistribution>
    <route id="w_s" edges="w_in s_out"/>
    <route id="w_e" edges="w_in e_out"/>
    <route id="w_n" edges="w_in n_out"/>
    <route id="s_e" edges="s_in e_out"/>
    <route id="s_n" edges="s_in n_out"/>
    <route id="s_w" edges="s_in w_out"/>
    <route id="e_n" edges="e_in n_out"/>
    <route id="e_w" edges="e_in w_out"/>
    <route id="e_s" edges="e_in s_out"/>
    <route id="n_w" edges="n_in w_out"/>
    <route id="n_s" edges="n_in s_out"/>
    <route id="n_e" edges="n_in e_out"/>
    <flow id="f_w_s" type="drivers" route="w_s" begin="0" end="600.0" period="exp(0.100000)" departLane="best" departSpeed="max"/>
    <flow id="f_w_e" type="drivers" route="w_e" begin="0" end="600.0" period="exp(0.300000)" departLane="best" departSpeed="max"/>
    <flow id="f_w_n" type="drivers" route="w_n" begin="0" end="600.0" period="exp(0.100000)" departLane="best" departSpeed="max"/>
    <flow id="f_s_e" type="drivers" route="s_e" begin="0" end="600.0" period="exp(0.100000)" departLane="best" departSpeed="max"/>
    <flow id="f_s_n" type="drivers" route="s_n" begin="0" end="600.0" period="exp(0.300000)" departLane="best" departSpeed="max"/>
    <flow id="f_s_w" type="drivers" route="s_w" begin="0" end="600.0" period="exp(0.100000)" departLane="best" departSpeed="max"/>
    <flow id="f_e_n" type="drivers" route="e_n" begin="0" end="600.0" period="exp(0.100000)" departLane="best" departSpeed="max"/>
    <flow id="f_e_w" type="drivers" route="e_w" begin="0" end="600.0" period="exp(0.300000)" departLane="best" departSpeed="max"/>
    <flow id="f_e_s" type="drivers" route="e_s" begin="0" end="600.0" period="exp(0.100000)" departLane="best" departSpeed="max"/>
    <flow id="f_n_w" type="drivers" route="n_w" begin="0" end="600.0" period="exp(0.100000)" departLane="best" departSpeed="max"/>
    <flow id="f_n_s" type="drivers" route="n_s" begin="0" end="600.0" period="exp(0.300000)" departLane="best" departSpeed="max"/>
    <flow id="f_n_e" type="drivers" route="n_e" begin="0" end="600.0" period="exp(0.100000)" departLane="best" departSpeed="max"/>
</routes>
