/* c_scheduled3: an FMI 3.0 FMU that offers only Scheduled Execution (a clock, tick, and a
 * variable it clocks), as an exporter of periodic tasks for a scheduler writes one. A
 * co-simulation master must refuse it for that reason before loading it; nothing here runs
 * (c_fmus.py generates every FMI 3.0 function but this one, each returning fmi3Error), the
 * binary is there so that the refusal is about the interface, not a missing file. */
#include "fmi3Functions.h"

const char *fmi3GetVersion(void) { return fmi3Version; }
