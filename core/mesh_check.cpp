#include "core/mesh_check.h"
