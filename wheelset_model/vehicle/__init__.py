"""The vehicle example: a train hauled by a four-axle locomotive, its four wheelsets (the native
wheelset FMU), two bogie drives with the anti-slip controller and the train's longitudinal
dynamics, as an SSP package run on libcosim and on the fmpy master (``docs/vehicle.md``).

* :mod:`.parameters` -- the train, the traction characteristic, the wet patch (cited sources);
* :mod:`.body`, :mod:`.drive` -- the car body and the bogie drive the two small FMUs adapt;
* :mod:`.fmu_variables` -- those FMUs' variables;
* :mod:`.ssp` -- SSP packages: write, read, run;
* :mod:`.scenario` -- the vehicle system and the wet-rail scenario.
"""
