<?xml version="1.0" encoding="UTF-8"?>
<edges>
    <edge id="out0" from="r0" to="x0" numLanes="1" speed="11.176" priority="1"/>
    <edge id="in0" from="e0" to="r0" numLanes="1" speed="11.176" priority="1"/>
    <edge id="out1" from="r1" to="x1" numLanes="1" speed="11.176" priority="1"/>
    <edge id="in1" from="x1" to="r1" numLanes="1" speed="11.176" priority="1"/>
    <edge id="out2" from="r2" to="x2" numLanes="1" speed="11.176" priority="1"/>
    <edge id="in2" from="x2" to="r2" numLanes="1" speed="11.176" priority="1"/>
    <edge id="out3" from="r3" to="x3" numLanes="1" speed="11.176" priority="1"/>
    <edge id="in3" from="x3" to="r3" numLanes="1" speed="11.176" priority="1"/>
    <edge id="ring0" from="r0" to="r1" numLanes="1" speed="11.176" priority="2" shape="22.00,0.00 22.00,6.91 20.26,8.56 19.46,10.27 18.51,11.89 17.42,13.43 16.21,14.88 14.88,16.21 13.43,17.42 11.89,18.51 10.27,19.46 8.56,20.26 6.91,22.00 0.00,22.00"/>
    <edge id="ring1" from="r1" to="r2" numLanes="1" speed="11.176" priority="2" shape="0.00,22.00 -6.91,22.00 -8.56,20.26 -10.27,19.46 -11.89,18.51 -13.43,17.42 -14.88,16.21 -16.21,14.88 -17.42,13.43 -18.51,11.89 -19.46,10.27 -20.26,8.56 -22.00,6.91 -22.00,0.00"/>
    <edge id="ring2" from="r2" to="r3" numLanes="1" speed="11.176" priority="2" shape="-22.00,0.00 -22.00,-6.91 -20.26,-8.56 -19.46,-10.27 -18.51,-11.89 -17.42,-13.43 -16.21,-14.88 -14.88,-16.21 -13.43,-17.42 -11.89,-18.51 -10.27,-19.46 -8.56,-20.26 -6.91,-22.00 -0.00,-22.00"/>
    <edge id="ring3" from="r3" to="r0" numLanes="1" speed="11.176" priority="2" shape="-0.00,-22.00 6.91,-22.00 8.56,-20.26 10.27,-19.46 11.89,-18.51 13.43,-17.42 14.88,-16.21 16.21,-14.88 17.42,-13.43 18.51,-11.89 19.46,-10.27 20.26,-8.56 22.00,-6.91 22.00,-0.00"/>
    <roundabout nodes="r0 r1 r2 r3" edges="ring0 ring1 ring2 ring3"/>
</edges>
