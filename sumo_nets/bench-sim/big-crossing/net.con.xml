<?xml version="1.0" encoding="UTF-8"?>
<connections>
    <connection from="w_in" to="s_out"/>
    <connection from="w_in" to="e_out"/>
    <connection from="w_in" to="n_out"/>
    <connection from="s_in" to="e_out"/>
    <connection from="s_in" to="n_out"/>
    <connection from="s_in" to="w_out"/>
    <connection from="e_in" to="n_out"/>
    <connection from="e_in" to="w_out"/>
    <connection from="e_in" to="s_out"/>
    <connection from="n_in" to="w_out"/>
    <connection from="n_in" to="s_out"/>
    <connection from="n_in" to="e_out"/>
</connections>
