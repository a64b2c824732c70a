"""The FMU slave source. Installed as ``wheelset_model.fmu_slave`` so that ``wheelset
build-fmu`` finds it; never imported by the library (the build reads the file)."""
