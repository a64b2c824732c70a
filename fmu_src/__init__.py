"""The FMU slave sources: the wheelset (``wheelset_rail.py``) and the vehicle example's car
body and bogie drive (``car_body.py``, ``bogie_drive.py``), each a thin adapter over the
library. Installed as ``wheelset_model.fmu_slave`` so that the build finds them; never
imported by the library (the build reads the files)."""
