#include "vdb_bake/cache/normal_cluster.h"

#include <algorithm>

#include <glm/geometric.hpp>

namespace vdb_bake {

std::vector<NormalCluster> clusterNormals(const std::vector<WeightedNormal>& normals,
                                          std::vector<uint32_t>* member) {
    std::vector<glm::dvec3> sums;  // weighted sums, oriented like the cluster's first normal
    std::vector<double> weights;
    if (member) member->clear();
    for (const auto& wn : normals) {
        const int best = matchCluster(
            sums.size(), [&](size_t c) { return glm::dot(wn.normal, glm::normalize(sums[c])); });
        if (member) member->push_back(best < 0 ? uint32_t(sums.size()) : uint32_t(best));
        if (best < 0) {
            sums.push_back(wn.normal * std::max(wn.weight, kMinDirectionWeight));
            weights.push_back(wn.weight);
        } else {
            const double sign = glm::dot(wn.normal, sums[size_t(best)]) < 0.0 ? -1.0 : 1.0;
            sums[size_t(best)] += sign * std::max(wn.weight, kMinDirectionWeight) * wn.normal;
            weights[size_t(best)] += wn.weight;
        }
    }
    std::vector<NormalCluster> out;
    for (size_t c = 0; c < sums.size(); ++c) out.push_back({glm::normalize(sums[c]), weights[c]});
    return out;
}

}  // namespace vdb_bake
