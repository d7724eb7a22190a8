<?xml version="1.0" encoding="UTF-8"?>
<nodes>
    <node id="j" x="0.00" y="0.00" type="zipper"/>
    <node id="main0" x="-200.00" y="0.00" type="priority"/>
    <node id="ramp0" x="-196.96" y="-34.73" type="priority"/>
    <node id="end" x="200.00" y="0.00" type="priority"/>
</nodes>
