<?xml version="1.0" encoding="UTF-8"?>
<nodes>
    <node id="c" x="0.00" y="0.00" type="allway_stop"/>
    <node id="w" x="-2500.00" y="-0.00" type="priority"/>
    <node id="s" x="-0.00" y="-2500.00" type="priority"/>
    <node id="e" x="2500.00" y="-0.00" type="priority"/>
    <node id="n" x="0.00" y="2500.00" type="priority"/>
</nodes>
