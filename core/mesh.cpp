#include "core/mesh.h"
