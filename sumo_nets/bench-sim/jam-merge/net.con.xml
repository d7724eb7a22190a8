<?xml version="1.0" encoding="UTF-8"?>
<connections>
    <connection from="main_in" to="main_out"/>
    <connection from="ramp_in" to="main_out"/>
</connections>
