// The elements' GEnum types, made from the library's option tables
// (speechface/options.h), so a property's values have the names and
// descriptions the tools and recipes use.
#pragma once

#include <glib-object.h>

#include "speechface/options.h"

// Registers type_name once (thread-safe) with t's values; returns the type.
GType option_enum_type(const char *type_name, const speechface::OptionTable &t, GType *once);
