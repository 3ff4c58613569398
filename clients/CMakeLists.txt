add_subdirectory(ground)
