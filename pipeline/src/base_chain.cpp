#include "base_chain.hpp"

#include "jointscan/core/errors.hpp"
#include "jointscan/core/parallel.hpp"
#include "part_alignment.hpp"

namespace jointscan::pipeline {

BaseChain align_base_chain(const std::vector<Scan>& scans, int r /* the root */, double spacing, double match_distance,
                           int threads, const Progress& progress, std::vector<std::string>* warnings) {
  const int n = static_cast<int>(scans.size());
  std::vector<Eigen::Isometry3d> T_root_from_base(n, Eigen::Isometry3d::Identity());
  std::vector<PreparedTarget> targets;
  targets.reserve(n);
  for (int i = 0; i < n; ++i) targets.emplace_back(scans[i].cloud, target_options(threads));
  const std::vector<int> order = outward_order(n, r);
  auto link = [&](int i, int nb) {
    const PointCloud source = subsample(scans[i].cloud, kRegistrationPoints);
    const Fit fit =
        best_registration(source, scans[i].noise, targets[nb], {Eigen::Isometry3d::Identity()}, match_distance);
    return better_with_global(source, scans[i].noise, subsample(scans[i].cloud, 4 * kRegistrationPoints), targets[nb],
                              subsample(scans[nb].cloud, 4 * kRegistrationPoints), match_distance, fit);
  };
  // Also each scan straight onto the reference from the identity: the object may have been
  // put back near its place each time, so that neighbours lie further apart than either
  // lies from the reference.
  std::vector<Fit> links(n), direct(n);
  parallel_for(static_cast<int>(order.size()), threads, [&](int o) {
    const int i = order[o];
    progress.scan("align", i, n, scans[i].file);
    links[i] = link(i, towards_reference(i, r));
    direct[i] = best_registration(subsample(scans[i].cloud, kRegistrationPoints), scans[i].noise, targets[r],
                                  {Eigen::Isometry3d::Identity()}, match_distance);
  });
  std::vector<std::vector<std::uint8_t>> on_chain(n);  // each scan's points on the chained part
  std::vector<char> placed(n, 0);
  placed[r] = 1;
  std::vector<double> link_sigma(n, 0.0);
  std::vector<std::string> apart;
  for (int i : order) {
    const int nb = kept_towards_reference(i, r, placed);  // skip scans left out
    if (nb != towards_reference(i, r)) links[i] = link(i, nb);
    if (links[i].score < kMinOverlapFraction) {
      apart.push_back(scans[i].file + " (" + fmt(100 * std::max(0.0, links[i].score), 0) +
                      "% of its points on " + scans[nb].file + ")");
      continue;
    }
    placed[i] = 1;
    Eigen::Isometry3d T_nb_from_i = links[i].T_target_from_source;
    // The link's motion explains these of nb's points.
    const std::vector<std::uint8_t> explained_nb =
        points_on(scans[nb].cloud, targets[i], T_nb_from_i.inverse(), match_distance);
    if (on_chain[nb].empty()) on_chain[nb] = explained_nb;  // the reference: its first link names the parts
    const PointCloud chained = part_points(scans[nb].cloud, on_chain[nb]);
    if (chained.size() >= kMinScanPoints) {
      const PreparedTarget part(chained, target_options(1));
      const PointCloud source = subsample(scans[i].cloud, kRegistrationPoints);
      // From the link and from the direct alignment, each refined on the chained part.
      Fit fit = best_registration(source, scans[i].noise, part, {T_nb_from_i}, match_distance);
      if (nb != r) {
        const Fit via_reference = best_registration(
            source, scans[i].noise, part, {T_root_from_base[nb].inverse() * direct[i].T_target_from_source}, match_distance);
        if (via_reference.score > fit.score) fit = via_reference;
      }
      // A link that leaves most of nb's chained points unexplained followed the other part:
      // the chained part's motion is a joint step away.
      std::size_t chained_explained = 0;
      for (std::size_t k = 0; k < explained_nb.size(); ++k) chained_explained += explained_nb[k] & on_chain[nb][k];
      if (2 * chained_explained < chained.size())
        fit = best_registration(source, scans[i].noise, part,
                              turned_link_starts(scans[i].cloud, targets[nb], links[i].T_target_from_source,
                                                 spacing, match_distance),
                              match_distance, fit, threads);
      T_nb_from_i = fit.T_target_from_source;
      on_chain[i] = points_on(scans[i].cloud, part, T_nb_from_i, match_distance);
      link_sigma[i] = surface_fit(subsample(part_points(scans[i].cloud, on_chain[i]), kRegistrationPoints), chained,
                                part, T_nb_from_i, match_distance).robust_sigma;
    } else {
      on_chain[i] = points_on(scans[i].cloud, targets[nb], T_nb_from_i, match_distance);
      link_sigma[i] = surface_fit(subsample(part_points(scans[i].cloud, on_chain[i]), kRegistrationPoints),
                                scans[nb].cloud, targets[nb], T_nb_from_i, match_distance).robust_sigma;
    }
    T_root_from_base[i] = T_root_from_base[nb] * T_nb_from_i;
  }
  if (!apart.empty()) {
    std::string list;
    for (const auto& a : apart) list += (list.empty() ? "" : ", ") + a;
    if (n - static_cast<int>(apart.size()) < 2)
      throw NoResultError("the scans do not overlap each other: " + list);
    warnings->push_back("skipped scans that do not overlap their neighbouring scan: " + list);
  }
  return {T_root_from_base, placed, link_sigma};
}

}  // namespace jointscan::pipeline
