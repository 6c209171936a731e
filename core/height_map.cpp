#include "core/height_map.h"
