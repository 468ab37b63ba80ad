within;
package Driveline "Automatic-transmission driveline of Kirtane et al.: engine, torque converter, gearbox and vehicle"
  annotation(Documentation(info = "<html><p>Plant models of the paper 'Gear Shift Schedule Optimization and Drive Line Modeling for Automatic Transmission'. Units are SI and written on every variable. See docs/model.md.</p></html>"));
end Driveline;
