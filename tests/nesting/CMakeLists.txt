# Independent nesting check (Boost.Geometry, not the nester's Clipper code) and its tests.
