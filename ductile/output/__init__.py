"""What a run leaves behind.

* ``rundir``: the run directory: frames (VTU series), ``state.npz``,
  ``summary.json``, ``energy.csv`` (:func:`rundir.run_scene`)
* ``render``: matplotlib pictures of the surface, energies and fragments
"""
