within Driveline;
package Constants "Physical constants, after Modelica.Constants"
  constant Real g_n(final unit = "m/s2") = 9.80665 "Standard acceleration of gravity on earth";
  annotation(Documentation(info = "<html>
<p>Constants with the names and values of <code>Modelica.Constants</code>:
<code>g_n</code> = 9.80665 m/s2, the standard acceleration of gravity (CGPM 1901), the
default of <code>Vehicle.gravity</code>.</p>
</html>"));
end Constants;
