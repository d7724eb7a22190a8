<?xml version="1.0" encoding="UTF-8"?>
<connections>
    <connection from="in0" to="ring0"/>
    <connection from="ring0" to="out1"/>
    <connection from="ring0" to="ring1"/>
    <connection from="ring1" to="out2"/>
    <connection from="ring1" to="ring2"/>
    <connection from="ring2" to="out3"/>
    <connection from="in1" to="ring1"/>
    <connection from="ring2" to="ring3"/>
    <connection from="ring3" to="out0"/>
    <connection from="in2" to="ring2"/>
    <connection from="ring3" to="ring0"/>
    <connection from="in3" to="ring3"/>
</connections>
