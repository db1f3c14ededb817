// The only translation unit that includes PCL (it is slow to compile). Only the classes'
// declarations are included: PCL's libraries hold their instantiations for PointXYZ.
#include "pcl_pipeline.hpp"

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/extract_polygonal_prism_data.h>
#include <pcl/segmentation/lccp_segmentation.h>
#include <pcl/segmentation/region_growing.h>
#include <pcl/segmentation/sac_segmentation.h>
#include <pcl/segmentation/supervoxel_clustering.h>
#include <pcl/surface/convex_hull.h>

#include <chrono>
#include <cmath>
#include <map>
#include <unordered_map>

#include "authors_fit.hpp"

namespace sqgrasp::baseline {
namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

// The workspace crop (the authors' filterCloud): points farther from the camera are
// dropped before anything else, so that RANSAC finds the table, not the floor beyond it.
constexpr float kMaxRange = 1.5f;  // m

// Key of the voxel holding p on a grid of `leaf` (pcl::VoxelGrid's floor(p / leaf)).
std::int64_t VoxelKey(const pcl::PointXYZ& p, double leaf) {
  const auto k = [leaf](float v) {
    return static_cast<std::int64_t>(std::floor(static_cast<double>(v) / leaf)) + (1 << 20);
  };
  return (k(p.x) << 42) | (k(p.y) << 21) | k(p.z);
}

}  // namespace

void RunPclPipeline(const OrganizedCloud& cloud, const PclOptions& options, PclFrame* frame) {
  *frame = PclFrame{};
  PclTiming& t = frame->timing;

  // input: the finite points (and their pixels), then the voxel grid.
  Clock::time_point t0 = Clock::now();
  Cloud::Ptr full(new Cloud);
  std::vector<std::int32_t> full_pixel;
  full->reserve(cloud.size());
  full_pixel.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Point3f& p = cloud[i];
    if (!IsFinite(p) || p.norm() > kMaxRange) continue;
    full->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    full_pixel.push_back(static_cast<std::int32_t>(i));
  }
  Cloud::Ptr input = full;
  const bool grid = options.voxel_leaf > 0.0;
  if (grid) {
    input.reset(new Cloud);
    pcl::VoxelGrid<pcl::PointXYZ> voxels;
    voxels.setInputCloud(full);
    const float leaf = static_cast<float>(options.voxel_leaf);
    voxels.setLeafSize(leaf, leaf, leaf);
    voxels.filter(*input);
  }
  t.input_ms = MsSince(t0);
  frame->points_in = static_cast<int>(input->size());
  if (input->size() < 10) return;

  // plane, and the points above it inside the plane's convex hull (the authors' prism).
  t0 = Clock::now();
  pcl::SACSegmentation<pcl::PointXYZ> sac;
  sac.setInputCloud(input);
  sac.setModelType(pcl::SACMODEL_PLANE);
  sac.setMethodType(pcl::SAC_RANSAC);
  sac.setDistanceThreshold(0.01);
  sac.setOptimizeCoefficients(true);
  pcl::PointIndices::Ptr plane_indices(new pcl::PointIndices);
  pcl::ModelCoefficients coefficients;
  sac.segment(*plane_indices, coefficients);
  if (plane_indices->indices.size() < 3 || coefficients.values.size() != 4) {
    t.plane_ms = MsSince(t0);
    return;
  }
  Eigen::Vector3d n(coefficients.values[0], coefficients.values[1], coefficients.values[2]);
  double d = coefficients.values[3];
  const double norm = n.norm();
  n /= norm;
  d /= norm;
  if (d < 0.0) n = -n, d = -d;  // the camera (origin) on the positive side
  frame->plane_found = true;
  frame->plane_C.n = n;
  frame->plane_C.d = d;
  Cloud::Ptr plane_cloud(new Cloud(*input, plane_indices->indices));
  Cloud::Ptr hull(new Cloud);
  pcl::ConvexHull<pcl::PointXYZ> chull;
  chull.setInputCloud(plane_cloud);
  chull.setDimension(2);
  chull.reconstruct(*hull);
  pcl::PointIndices::Ptr above_indices(new pcl::PointIndices);
  if (hull->size() >= 3) {
    pcl::ExtractPolygonalPrismData<pcl::PointXYZ> prism;
    prism.setInputCloud(input);
    prism.setInputPlanarHull(hull);
    prism.setHeightLimits(0.01, 0.5);
    prism.segment(*above_indices);
  }
  // The prism's height is unsigned: keep the camera's side of the table.
  Cloud::Ptr above(new Cloud);
  std::vector<int> above_to_input;
  for (int i : above_indices->indices) {
    const pcl::PointXYZ& p = (*input)[i];
    if (n.dot(Eigen::Vector3d(p.x, p.y, p.z)) + d > 0.0) {
      above->push_back(p);
      above_to_input.push_back(i);
    }
  }
  t.plane_ms = MsSince(t0);
  frame->points_above = static_cast<int>(above->size());
  if (above->size() < 10) return;

  // normals + segment.
  std::vector<pcl::PointIndices> segments;
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  const int min_points = options.min_object_points;
  if (options.segmenter == Segmenter::kRegionGrowing) {
    t0 = Clock::now();
    pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
    pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
    ne.setSearchMethod(tree);
    ne.setInputCloud(above);
    ne.setKSearch(30);
    ne.compute(*normals);
    t.normals_ms = MsSince(t0);
    t0 = Clock::now();
    pcl::RegionGrowing<pcl::PointXYZ, pcl::Normal> rg;
    rg.setMinClusterSize(min_points);
    rg.setMaxClusterSize(10000000);
    rg.setSearchMethod(tree);
    rg.setNumberOfNeighbours(30);
    rg.setInputCloud(above);
    rg.setInputNormals(normals);
    rg.setSmoothnessThreshold(static_cast<float>(3.0 / 180.0 * M_PI));
    rg.setCurvatureThreshold(1.0);
    rg.extract(segments);
    t.segment_ms = MsSince(t0);
  } else if (options.segmenter == Segmenter::kLccp) {
    t0 = Clock::now();
    const float voxel_resolution = 0.0075f, seed_resolution = 0.03f;
    pcl::SupervoxelClustering<pcl::PointXYZ> super(voxel_resolution, seed_resolution);
    super.setUseSingleCameraTransform(false);
    super.setInputCloud(above);
    super.setColorImportance(0.0f);
    super.setSpatialImportance(1.0f);
    super.setNormalImportance(4.0f);
    std::map<std::uint32_t, pcl::Supervoxel<pcl::PointXYZ>::Ptr> supervoxels;
    super.extract(supervoxels);
    std::multimap<std::uint32_t, std::uint32_t> adjacency;
    super.getSupervoxelAdjacency(adjacency);
    pcl::LCCPSegmentation<pcl::PointXYZ> lccp;
    lccp.setConcavityToleranceThreshold(10.0f);
    lccp.setSanityCheck(true);
    lccp.setSmoothnessCheck(true, voxel_resolution, seed_resolution, 0.1f);
    lccp.setKFactor(0);
    lccp.setInputSupervoxels(supervoxels, adjacency);
    lccp.setMinSegmentSize(3);
    lccp.segment();
    pcl::PointCloud<pcl::PointXYZL>::Ptr labelled = super.getLabeledCloud();
    lccp.relabelCloud(*labelled);
    std::unordered_map<std::uint32_t, int> segment_of_label;
    for (int i = 0; i < static_cast<int>(labelled->size()); ++i) {
      const std::uint32_t label = (*labelled)[i].label;
      if (label == 0) continue;
      auto [it, added] = segment_of_label.try_emplace(label, static_cast<int>(segments.size()));
      if (added) segments.emplace_back();
      segments[it->second].indices.push_back(i);
    }
    std::erase_if(segments, [min_points](const pcl::PointIndices& s) {
      return static_cast<int>(s.indices.size()) < min_points;
    });
    t.segment_ms = MsSince(t0);
  } else {
    t0 = Clock::now();
    pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
    ec.setClusterTolerance(0.01);
    ec.setMinClusterSize(min_points);
    ec.setMaxClusterSize(10000000);
    ec.setSearchMethod(tree);
    ec.setInputCloud(above);
    ec.extract(segments);
    t.segment_ms = MsSince(t0);
  }

  // objects: outlier removal, mirroring through the centroid.
  t0 = Clock::now();
  frame->objects.resize(segments.size());
  for (std::size_t k = 0; k < segments.size(); ++k) {
    Cloud::Ptr segment(new Cloud(*above, segments[k].indices));
    Cloud filtered;
    pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
    sor.setInputCloud(segment);
    sor.setMeanK(5);
    sor.setStddevMulThresh(0.8);
    sor.filter(filtered);
    PclObject& o = frame->objects[k];
    Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
    for (const pcl::PointXYZ& p : filtered) centroid += p.getVector3fMap();
    centroid /= static_cast<float>(std::max<std::size_t>(filtered.size(), 1));
    o.visible = static_cast<int>(filtered.size());
    o.points_C.reserve(2 * filtered.size());
    for (const pcl::PointXYZ& p : filtered) o.points_C.push_back(p.getVector3fMap());
    for (const pcl::PointXYZ& p : filtered)
      o.points_C.push_back(2.0f * centroid - p.getVector3fMap());
  }
  t.objects_ms = MsSince(t0);

  // fit.
  t0 = Clock::now();
  for (PclObject& o : frame->objects) {
    const AuthorsFit fit = FitAuthorsLm(o.points_C);
    o.fitted = fit.ok;
    o.sq_C = fit.sq;
    o.rms_m = fit.rms_m;
    o.evaluations = fit.evaluations;
  }
  t.fit_ms = MsSince(t0);

  // Untimed: the pixels of every object, for the quality figures.
  std::unordered_map<std::int64_t, std::vector<std::int32_t>> pixels_of_voxel;
  std::vector<std::int64_t> voxel_key;
  if (grid) {
    for (std::size_t i = 0; i < full->size(); ++i)
      pixels_of_voxel[VoxelKey((*full)[i], options.voxel_leaf)].push_back(full_pixel[i]);
  }
  for (std::size_t k = 0; k < segments.size(); ++k) {
    std::vector<std::int32_t>& pixels = frame->objects[k].pixels;
    for (int i : segments[k].indices) {
      const int j = above_to_input[i];
      if (!grid) {
        pixels.push_back(full_pixel[j]);
      } else {
        const auto it = pixels_of_voxel.find(VoxelKey((*input)[j], options.voxel_leaf));
        if (it != pixels_of_voxel.end())
          pixels.insert(pixels.end(), it->second.begin(), it->second.end());
      }
    }
  }
}

}  // namespace sqgrasp::baseline
