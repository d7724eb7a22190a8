<?xml version="1.0" encoding="UTF-8"?>
<nodes>
    <node id="r0" x="22.00" y="0.00" type="priority"/>
    <node id="x0" x="99.27" y="20.71" type="priority"/>
    <node id="e0" x="78.57" y="-56.57" type="priority"/>
    <node id="r1" x="0.00" y="22.00" type="priority"/>
    <node id="x1" x="0.00" y="102.00" type="priority"/>
    <node id="r2" x="-22.00" y="0.00" type="priority"/>
    <node id="x2" x="-102.00" y="0.00" type="priority"/>
    <node id="r3" x="-0.00" y="-22.00" type="priority"/>
    <node id="x3" x="-0.00" y="-102.00" type="priority"/>
</nodes>
