<?xml version="1.0" encoding="UTF-8"?>
<nodes>
    <node id="r0" x="22.00" y="0.00" type="priority_stop"/>
    <node id="x0" x="91.28" y="-40.00" type="priority"/>
    <node id="e0" x="56.64" y="20.00" type="priority"/>
    <node id="r1" x="0.00" y="22.00" type="priority_stop"/>
    <node id="x1" x="0.00" y="102.00" type="priority"/>
    <node id="r2" x="-22.00" y="0.00" type="priority_stop"/>
    <node id="x2" x="-102.00" y="0.00" type="priority"/>
    <node id="r3" x="-0.00" y="-22.00" type="priority_stop"/>
    <node id="x3" x="-0.00" y="-102.00" type="priority"/>
</nodes>
