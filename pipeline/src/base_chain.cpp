#include "base_chain.hpp"

#include <utility>

#include "jointscan/core/errors.hpp"
#include "jointscan/core/parallel.hpp"
#include "part_alignment.hpp"

namespace jointscan::pipeline {

namespace {

// The chain as it grows outward from the root r: the scans placed so far, their poses and
// their points on the chained part.
struct ChainBuilder {
  ChainBuilder(const std::vector<Scan>& scans, const std::vector<PreparedTarget>& targets, int r, double spacing,
               double match_distance, int threads)
      : scans(scans), targets(targets), r(r), spacing(spacing), match_distance(match_distance), threads(threads),
        chain{std::vector<Eigen::Isometry3d>(scans.size(), Eigen::Isometry3d::Identity()),
              std::vector<char>(scans.size(), 0), std::vector<double>(scans.size(), 0.0)},
        on_chain(scans.size()) {}

  const std::vector<Scan>& scans;
  const std::vector<PreparedTarget>& targets;  // one per scan
  const int r;                                 // the root
  const double spacing, match_distance;
  const int threads;
  BaseChain chain;
  std::vector<std::vector<std::uint8_t>> on_chain;  // each scan's points on the chained part

  // Scan i onto scan nb from the identity, replaced by the global pre-alignment when that
  // scores better.
  Fit link(int i, int nb) const {
    const PointCloud source = subsample(scans[i].cloud, kRegistrationPoints);
    const Fit fit =
        best_registration(source, scans[i].noise, targets[nb], {Eigen::Isometry3d::Identity()}, match_distance);
    return better_with_global(source, scans[i].noise, subsample(scans[i].cloud, 4 * kRegistrationPoints), targets[nb],
                              subsample(scans[nb].cloud, 4 * kRegistrationPoints), match_distance, fit);
  }

  // Scan i placed by its link onto nb (placed already), link_to_nb: the link refined on nb's
  // points on the chained part when there are enough of them, i's points on that part, the
  // link's sigma and i's pose in the root's frame.
  void place(int i, int nb, const Fit& link_to_nb, const Fit& direct) {
    chain.placed[i] = 1;
    Eigen::Isometry3d T_nb_from_i = link_to_nb.T_target_from_source;
    // The link's motion explains these of nb's points.
    const std::vector<std::uint8_t> explained_nb =
        points_on(scans[nb].cloud, targets[i], T_nb_from_i.inverse(), match_distance);
    if (on_chain[nb].empty()) on_chain[nb] = explained_nb;  // the reference: its first link names the parts
    const PointCloud chained = part_points(scans[nb].cloud, on_chain[nb]);
    if (chained.size() >= kMinScanPoints) {
      const PreparedTarget part(chained, target_options(1));
      T_nb_from_i =
          fit_on_chained_part(i, nb, chained, part, explained_nb, link_to_nb, direct).T_target_from_source;
      on_chain[i] = points_on(scans[i].cloud, part, T_nb_from_i, match_distance);
      chain.link_sigma[i] = surface_fit(subsample(part_points(scans[i].cloud, on_chain[i]), kRegistrationPoints),
                                        chained, part, T_nb_from_i, match_distance).robust_sigma;
    } else {
      on_chain[i] = points_on(scans[i].cloud, targets[nb], T_nb_from_i, match_distance);
      chain.link_sigma[i] = surface_fit(subsample(part_points(scans[i].cloud, on_chain[i]), kRegistrationPoints),
                                        scans[nb].cloud, targets[nb], T_nb_from_i, match_distance).robust_sigma;
    }
    chain.T_root_from_base[i] = chain.T_root_from_base[nb] * T_nb_from_i;
  }

  // Scan i on nb's `chained` points (`part` prepared from them); `explained_nb` are the points
  // of nb that the motion of link_to_nb explains, `direct` scan i's fit straight onto the root.
  Fit fit_on_chained_part(int i, int nb, const PointCloud& chained, const PreparedTarget& part,
                          const std::vector<std::uint8_t>& explained_nb, const Fit& link_to_nb,
                          const Fit& direct) const {
    const PointCloud source = subsample(scans[i].cloud, kRegistrationPoints);
    // From the link and from the direct alignment, each refined on the chained part.
    Fit fit = best_registration(source, scans[i].noise, part, {link_to_nb.T_target_from_source}, match_distance);
    if (nb != r) {
      const Fit via_reference = best_registration(
          source, scans[i].noise, part, {chain.T_root_from_base[nb].inverse() * direct.T_target_from_source},
          match_distance);
      if (via_reference.score > fit.score) fit = via_reference;
    }
    // A link that leaves most of nb's chained points unexplained followed the other part:
    // the chained part's motion is a joint step away.
    std::size_t chained_explained = 0;
    for (std::size_t k = 0; k < explained_nb.size(); ++k) chained_explained += explained_nb[k] & on_chain[nb][k];
    if (2 * chained_explained < chained.size())
      fit = best_registration(source, scans[i].noise, part,
                              turned_link_starts(scans[i].cloud, targets[nb], link_to_nb.T_target_from_source,
                                                 spacing, match_distance),
                              match_distance, fit, threads);
    return fit;
  }
};

}  // namespace

BaseChain align_base_chain(const std::vector<Scan>& scans, int r /* the root */, double spacing, double match_distance,
                           int threads, const Progress& progress, std::vector<std::string>* warnings) {
  const int n = static_cast<int>(scans.size());
  std::vector<PreparedTarget> targets;
  targets.reserve(n);
  for (int i = 0; i < n; ++i) targets.emplace_back(scans[i].cloud, target_options(threads));
  ChainBuilder builder(scans, targets, r, spacing, match_distance, threads);
  const std::vector<int> order = outward_order(n, r);
  // Also each scan straight onto the reference from the identity: the object may have been
  // put back near its place each time, so that neighbours lie further apart than either
  // lies from the reference.
  std::vector<Fit> links(n), direct(n);
  parallel_for(static_cast<int>(order.size()), threads, [&](int o) {
    const int i = order[o];
    progress.scan("align", i, n, scans[i].file);
    links[i] = builder.link(i, towards_reference(i, r));
    direct[i] = best_registration(subsample(scans[i].cloud, kRegistrationPoints), scans[i].noise, targets[r],
                                  {Eigen::Isometry3d::Identity()}, match_distance);
  });
  builder.chain.placed[r] = 1;
  std::vector<std::string> apart;
  for (int i : order) {
    const int nb = kept_towards_reference(i, r, builder.chain.placed);  // skip scans left out
    if (nb != towards_reference(i, r)) links[i] = builder.link(i, nb);
    if (links[i].score < kMinOverlapFraction) {
      apart.push_back(scans[i].file + " (" + fmt(100 * std::max(0.0, links[i].score), 0) +
                      "% of its points on " + scans[nb].file + ")");
      continue;
    }
    builder.place(i, nb, links[i], direct[i]);
  }
  if (!apart.empty()) {
    std::string list;
    for (const auto& a : apart) list += (list.empty() ? "" : ", ") + a;
    if (n - static_cast<int>(apart.size()) < 2)
      throw NoResultError("the scans do not overlap each other: " + list);
    warnings->push_back("skipped scans that do not overlap their neighbouring scan: " + list);
  }
  return std::move(builder.chain);
}

}  // namespace jointscan::pipeline
