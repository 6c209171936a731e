#include "core/cutter.h"
