# The side-by-side benchmark against the usual PCL pipeline (issue 15): bench_baseline.
# Opt-in (-DSQGRASP_BASELINE=ON) and only with Debian's libpcl-dev; never part of the main
# build, the tests or CI. pcl_pipeline.cpp is the only file that includes PCL.
find_package(PCL 1.10 QUIET COMPONENTS common search kdtree octree sample_consensus filters
  features segmentation surface)
if(NOT PCL_FOUND)
  message(WARNING "SQGRASP_BASELINE is on but PCL was not found (apt-get install -y libpcl-dev): "
    "tools/baseline is skipped")
  return()
endif()
add_executable(bench_baseline bench_baseline.cpp pcl_pipeline.cpp authors_fit.cpp stage_figure.cpp)
target_include_directories(bench_baseline SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
# GCC 12 reports a use-after-free inside pcl::PointCloud::reserve's inlined std::vector code (a
# known false positive of -Wuse-after-free); PCL's own code, not ours.
set_source_files_properties(pcl_pipeline.cpp PROPERTIES COMPILE_OPTIONS -Wno-use-after-free)
target_link_directories(bench_baseline PRIVATE ${PCL_LIBRARY_DIRS})
target_compile_definitions(bench_baseline PRIVATE ${PCL_DEFINITIONS}
  SQGRASP_DATA_DIR="${SQGRASP_DATA_DIR}")
target_link_libraries(bench_baseline PRIVATE ${PCL_LIBRARIES} sqgrasp_bench_common sqgrasp_config
  sqgrasp_pipeline sqgrasp_sim sqgrasp_io)
