#include "gcode/move.h"
