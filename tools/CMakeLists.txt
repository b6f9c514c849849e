# One folder per part of src/ or tools/; each declares its own targets.
add_subdirectory(calibrate)
add_subdirectory(eval)
add_subdirectory(experiment)
add_subdirectory(inspect)
add_subdirectory(render)
add_subdirectory(replay)
add_subdirectory(wirestats)
