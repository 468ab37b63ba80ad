within Driveline;
package Units "Non-SI units as factors to SI, for writing defaults in the units of the sources"
  constant Real rpm(final unit = "rad/s") = 0.10471975511965977
    "One revolution per minute in rad/s, pi/30: write 800 rpm as 800*Units.rpm";
  annotation(Documentation(info = "<html>
<p>A value given in a non-SI unit is written as the number times the unit's constant, so
that a default reads as in its source: <code>idleSpeed = 800*Units.rpm</code> is 800 rpm
in rad/s. Dividing by the constant converts the other way: a gain of 0.01 per rpm is
<code>0.01/Units.rpm</code> per rad/s.</p>
<p><code>rpm</code> = &pi;/30 rad/s = 2&pi; rad per 60 s, written as a literal, the double
<code>math.pi/30</code> of Python: the exporter's Modelica front end
(pymoca 0.12) substitutes package constants only when their value is a literal
(see docs/export.md). The same factor converts the vehicle file's rpm values
(<code>orchestrator/vehicles</code>), so the defaults equal them bit for bit.</p>
</html>"));
end Units;
