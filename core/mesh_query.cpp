#include "core/mesh_query.h"
