# Predictor: GP regression and fits, kinematic baselines, foresight-predict (see predictor/README.md).
# No DDS and no learner code here (DESIGN.md "Dependency rules").

# SuiteSparse ships no CMake config on Debian 12: find CHOLMOD's header and library directly.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_path(LBFGSPP_INCLUDE_DIR LBFGSB.h REQUIRED)  # liblbfgspp-dev (header-only)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)

add_library(foresight_predictor
  src/gaussian_process.cpp
  src/lbfgs.cpp
  src/gp_fit.cpp
  src/cholmod_lml.cpp
  src/track.cpp
  src/baselines.cpp
  src/gp_predictor.cpp
  src/kinematic_predictor.cpp
  src/predictor_config.cpp
  src/prediction_config.cpp)
target_include_directories(foresight_predictor PUBLIC include)
target_include_directories(foresight_predictor SYSTEM PRIVATE ${CHOLMOD_INCLUDE_DIR} ${LBFGSPP_INCLUDE_DIR})
target_link_libraries(foresight_predictor PUBLIC foresight_common Eigen3::Eigen PRIVATE ${CHOLMOD_LIBRARY})

add_executable(foresight-predict tools/foresight_predict.cpp)
target_link_libraries(foresight-predict PRIVATE foresight_predictor)

# Prediction datasets recorded from the multi-agent environment (one HDF5 file per split + JSON
# index). Debian's libhdf5-dev through pkg-config (FindHDF5 needs the C language enabled).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET GLOBAL hdf5)
add_library(foresight_predict_data src/dataset.cpp src/h5_file.cpp)
# The GP correction of the chain's K from kinematic predictions (k_correction.hpp).
target_sources(foresight_predict_data PRIVATE src/k_correction.cpp)
# Env tracks and their predictions (env_tracks.hpp), the safety prioritizer's look-ahead (look_ahead.hpp).
target_sources(foresight_predict_data PRIVATE src/env_tracks.cpp src/look_ahead.cpp)
target_include_directories(foresight_predict_data PUBLIC include)
target_link_libraries(foresight_predict_data PUBLIC foresight_predictor foresight_env foresight_common nlohmann_json::nlohmann_json
                                             PRIVATE PkgConfig::HDF5)

# The HPN and the prediction chain. libtorch is PRIVATE with SYSTEM includes (as in learner/):
# no public header includes a torch header.
find_package(Torch REQUIRED)
add_library(foresight_hpn src/hpn.cpp src/sequence_predictors.cpp src/model_file.cpp)
target_include_directories(foresight_hpn PUBLIC include)
target_include_directories(foresight_hpn SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
target_link_libraries(foresight_hpn PUBLIC foresight_common foresight_predictor PRIVATE nlohmann_json::nlohmann_json ${TORCH_LIBRARIES})
target_link_libraries(foresight-predict PRIVATE foresight_predict_data foresight_hpn)
# train-kinematic: the LSTM/AE kinematic baselines (sequence_predictors.hpp) on recorded tracks.
target_sources(foresight-predict PRIVATE tools/cmd_train_kinematic.cpp)
# chain-strip: VM pictures (foresight_render) with OpenCV text labels.
target_sources(foresight-predict PRIVATE tools/cmd_chain_strip.cpp)
target_link_libraries(foresight-predict PRIVATE foresight_render ${OpenCV_LIBS})
target_include_directories(foresight-predict SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
# eval (PE / PRE reports); eval and plot-losses draw with foresight_plot (common/plot.hpp).
target_sources(foresight-predict PRIVATE tools/cmd_eval.cpp)
target_link_libraries(foresight-predict PRIVATE foresight_plot)
# fit-gp: offline shared GP hyperparameters over a dataset (the online mode's config).
target_sources(foresight-predict PRIVATE tools/cmd_fit_gp.cpp)

# The HPN chain on a live environment (env_chain.hpp): VFN+P's actors and evaluator.
add_library(foresight_env_chain src/env_chain.cpp)
target_include_directories(foresight_env_chain PUBLIC include)
target_link_libraries(foresight_env_chain PUBLIC foresight_hpn foresight_predict_data)
