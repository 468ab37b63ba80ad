within Driveline;
package Tables "Linear interpolation in 1-D and 2-D tables"

  function interp1 "Linear interpolation in a 1-D table y(x)"
    input Real x[:] "Breakpoints, strictly increasing";
    input Real y[size(x, 1)] "Values at the breakpoints";
    input Real u "Where to interpolate";
    input Boolean extrapolate = false
      "true: extend the end segments linearly (Simulink's default); false: hold the end values";
    output Real v "Interpolated value";
  protected
    Integer n = size(x, 1);
    Integer i = 1 "Segment x[i] .. x[i+1] that holds u";
    Real uc "u, clamped to the breakpoints unless extrapolating";
  algorithm
    uc := if extrapolate then u else min(max(u, x[1]), x[n]);
    while i < n - 1 and uc >= x[i + 1] loop
      i := i + 1;
    end while;
    v := y[i] + (y[i + 1] - y[i])*(uc - x[i])/(x[i + 1] - x[i]);
    annotation(Documentation(info = "<html>
<p>v = y[i] + (y[i+1] - y[i]) (u - x[i]) / (x[i+1] - x[i]) on the segment x[i] .. x[i+1] that
holds u; u is clamped to x[1] .. x[end] unless <code>extrapolate</code>, when the end segments
are extended.</p>
</html>"));
  end interp1;

  function interp2 "Bilinear interpolation in a 2-D table z(x1, x2)"
    input Real x1[:] "Row breakpoints, strictly increasing";
    input Real x2[:] "Column breakpoints, strictly increasing";
    input Real z[size(x1, 1), size(x2, 1)] "Values at the grid points";
    input Real u1 "Where to interpolate along x1";
    input Real u2 "Where to interpolate along x2";
    input Boolean extrapolate = false
      "true: extend the edge cells linearly (Simulink's default); false: hold the edge values";
    output Real v "Interpolated value";
  protected
    Integer n1 = size(x1, 1);
    Integer n2 = size(x2, 1);
    Integer i = 1 "Row cell that holds u1";
    Integer j = 1 "Column cell that holds u2";
    Real uc1 "u1, clamped unless extrapolating";
    Real uc2 "u2, clamped unless extrapolating";
    Real s "Fraction of the way along the row cell";
    Real t "Fraction of the way along the column cell";
  algorithm
    uc1 := if extrapolate then u1 else min(max(u1, x1[1]), x1[n1]);
    uc2 := if extrapolate then u2 else min(max(u2, x2[1]), x2[n2]);
    while i < n1 - 1 and uc1 >= x1[i + 1] loop
      i := i + 1;
    end while;
    while j < n2 - 1 and uc2 >= x2[j + 1] loop
      j := j + 1;
    end while;
    s := (uc1 - x1[i])/(x1[i + 1] - x1[i]);
    t := (uc2 - x2[j])/(x2[j + 1] - x2[j]);
    v := (1 - s)*(1 - t)*z[i, j] + s*(1 - t)*z[i + 1, j] + (1 - s)*t*z[i, j + 1] + s*t*z[i + 1, j + 1];
    annotation(Documentation(info = "<html>
<p>Bilinear interpolation in the grid cell that holds (u1, u2): with s and t the fractions of
the way along the cell, v = (1-s)(1-t) z[i,j] + s(1-t) z[i+1,j] + (1-s)t z[i,j+1] + st z[i+1,j+1];
the inputs are clamped to the grid unless <code>extrapolate</code>.</p>
</html>"));
  end interp2;
  annotation(Documentation(info = "<html>
<p>Linear (<code>interp1</code>) and bilinear (<code>interp2</code>) interpolation in tables
given as Modelica arrays, with plain Modelica bodies (a <code>while</code> search, no external
functions) that any Modelica tool compiles. Outside the breakpoints a table holds its edge values
(<code>extrapolate = false</code>) or extends its edge segments linearly (<code>true</code>,
Simulink's default). The project's exporter does not translate these bodies: it recognises the
calls by name and emits CasADi linear interpolants with the same semantics, whose grid and
values stay tunable FMU parameters (docs/export.md).</p>
</html>"));
end Tables;
