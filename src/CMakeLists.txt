# The installed libraries, one target per layer:
#   ngrc::core         plants, features, ridge, model, controller, closed loop,
#                      training, orbits, model files (Eigen + nlohmann-json)
#   ngrc::experiments  the Monte-Carlo engine and the TOML-configured
#                      experiment kinds (adds TBB and toml++)
add_subdirectory(core)
add_subdirectory(experiments)
