# libcranio_core: geometry, planning, perception, execution, simulation and storage.
# No network and no dlopen here (see docs/architecture in README).
add_library(cranio_core STATIC
  auth/roles.cc
  auth/token_store.cc
  execution/completion.cc
  execution/groove_floor.cc
  execution/executor.cc
  execution/path.cc
  execution/projection.cc
  geometry/ct_import.cc
  geometry/dicom_series.cc
  geometry/mesh_io.cc
  geometry/model_import.cc
  geometry/ply_header.cc
  geometry/triangle_mesh.cc
  geometry/volume_slice.cc
  geometry/thickness_map.cc
  perception/abf.cc
  perception/cma_engine.cc
  perception/dataset.cc
  perception/evaluate.cc
  perception/features.cc
  perception/metrics.cc
  perception/model_file.cc
  perception/net_config.cc
  perception/threshold_detector.cc
  perception/ring_calibration.cc
  perception/tone_meter.cc
  phantom/anatomical_skull.cc
  phantom/ct_tissue.cc
  phantom/phantom_skull.cc
  phantom/raster.cc
  phantom/skull_template.cc
  phantom/sphere_grid.cc
  phantom/synthetic_ct.cc
  phantom/thickness_picture.cc
  phantom/thickness_map.cc
  phantom/vault_anatomy.cc
  phantom/vault_statistics.cc
  phantom/window_sites.cc
  planning/ball_clearance.cc
  planning/contours.cc
  planning/gap_report.cc
  planning/inner_surface.cc
  plot/perception_plot.cc
  plot/scatter_plot.cc
  plot/trial_plot.cc
  planning/cylinder_frame.cc
  planning/plan_json.cc
  planning/planner.cc
  planning/spiral.cc
  planning/tool_orientation.cc
  planning/wall_intersector.cc
  planning/wall_profile.cc
  recording/recording.cc
  recording/sensor_source.cc
  robot/inverse_kinematics.cc
  robot/tool_twist.cc
  robot/kinematic_chain.cc
  simulation/bone_dexels.cc
  simulation/ct_columns.cc
  simulation/mesh_columns.cc
  simulation/cutting_force.cc
  simulation/phantom_columns.cc
  simulation/plate_trial.cc
  simulation/sim_cell.cc
  simulation/sound_synth.cc
  simulation/spiral_trial.cc
  simulation/trial_skull.cc
  storage/audit_log.cc
  storage/blob_store.cc
  storage/database.cc
  storage/postgres_backend.cc
  storage/migrations.cc
  util/bounded_json.cc
  util/clock.cc
  util/hash.cc)
add_library(cranio::core ALIAS cranio_core)
target_include_directories(cranio_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cranio_core PUBLIC cranio::api Eigen3::Eigen nlohmann_json::nlohmann_json
  SQLite::SQLite3 OpenSSL::Crypto Threads::Threads PkgConfig::FFTW PRIVATE PostgreSQL::PostgreSQL CGAL::CGAL PkgConfig::SNDFILE ${urdfdom_LIBRARIES} assimp::assimp PkgConfig::LIBZIP ${VTK_LIBRARIES} gdcmMSFF)
target_compile_options(cranio_core PRIVATE ${CRANIO_WARNINGS})
cranio_precompile(cranio_core)

# Training needs libtorch; nothing on the control path links it (the engine runs the weights
# with Eigen), so craniod and the plugins stay free of it.
add_library(cranio_perception_train STATIC
  perception/train/cma_net.cc
  perception/train/trainer.cc)
add_library(cranio::perception_train ALIAS cranio_perception_train)
target_link_libraries(cranio_perception_train PUBLIC cranio::core ${TORCH_LIBRARIES})
target_compile_options(cranio_perception_train PRIVATE ${CRANIO_WARNINGS})
cranio_precompile(cranio_perception_train HEADERS <torch/torch.h>)

# Registration (PCL + OpenCV) for craniod's /registrations and /hand-eye routes and the tools.
add_library(cranio_registration STATIC
  registration/hand_eye.cc
  registration/model_registration.cc
  registration/nearest_grid.cc
  registration/point_cloud.cc
  registration/robust_icp.cc
  registration/simulated_view.cc
  registration/skull_views.cc
  registration/surface_model.cc
  registration/surface_registration.cc)
add_library(cranio::registration ALIAS cranio_registration)
target_include_directories(cranio_registration SYSTEM PRIVATE ${PCL_INCLUDE_DIRS} ${OPENCV_INCLUDE_DIR})
target_compile_definitions(cranio_registration PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(cranio_registration PUBLIC cranio::core PRIVATE ${PCL_LIBRARIES}
  ${OPENCV_CALIB3D_LIBRARY} ${OPENCV_CORE_LIBRARY})
# GCC 12 reports -Warray-bounds / -Wuse-after-free inside Eigen's SSE code as PCL's
# templates instantiate it (known false positives); everything else stays on.
target_compile_options(cranio_registration PRIVATE ${CRANIO_WARNINGS} -Wno-array-bounds
  -Wno-use-after-free)
