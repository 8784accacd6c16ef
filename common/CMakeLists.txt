# common/: two modules (docs/architecture.md): base (layer 0) and transport (layer 1).
add_subdirectory(base)
add_subdirectory(transport)
