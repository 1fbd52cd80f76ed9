"""Figures of the pump model, drawn with matplotlib's Agg backend (no display needed).

One module per stage of the pipeline, each a set of plain functions that take arrays or the
stage's result (in SI, as the library holds them), draw in engineering units (mm, mm^2, mm^3,
deg, written into the axis labels) and return the paths of the files they saved:

* :mod:`.geometry`: the gear pair at a shaft angle (teeth, chambers, relief grooves, housing
  bores, throats), the chamber volumes V1(phi), V2(phi), the openings (radial, groove) and the
  gaps (throats, flank gap, tip gap) against the shaft angle; :func:`.geometry.geometry_figures`
  draws them all for one :class:`~gpjax_pump.geometry.build.Geometry`;
* :mod:`.simulate`: one operating point's chamber pressures, flow ripple, leakages, gear forces
  over a pitch and journal-bearing loci;
* :mod:`.sweep`: a performance map's flow, torque, losses and efficiency contours;
* :mod:`.calibrate`: a calibration's model against the bench data.

Conventions shared by the modules:

* Figures are :class:`matplotlib.figure.Figure` objects with an Agg canvas, never pyplot: no
  global state, no backend selection, safe to call from a library or a test.
* Every file is written whole or not at all (:func:`.geometry.save_figure` renders into memory
  and hands the bytes to :func:`gpjax_pump.edges.atomic_write_bytes`), so an error never leaves
  a half-written figure behind.
* The frame is the model's: gear 1 (driving) below with its centre at the origin, gear 2 above
  at (0, I), delivery on +x, suction on -x; shaft angles in degrees.

matplotlib is imported lazily by the plotting modules, so importing :mod:`gpjax_pump` does not
pay for it.
"""
