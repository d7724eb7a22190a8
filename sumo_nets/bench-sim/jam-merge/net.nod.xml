<?xml version="1.0" encoding="UTF-8"?>
<nodes>
    <node id="j" x="0.00" y="0.00" type="zipper"/>
    <node id="main0" x="-400.00" y="0.00" type="priority"/>
    <node id="ramp0" x="-386.37" y="-103.53" type="priority"/>
    <node id="end" x="300.00" y="0.00" type="priority"/>
</nodes>
