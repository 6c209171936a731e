#include "core/sdf_grid.h"
