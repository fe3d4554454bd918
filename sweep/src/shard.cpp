#include "kite/shard.hpp"

#include "kite/io.hpp"
#include "kite/version.hpp"

#include <algorithm>
#include <map>

namespace kite {

namespace {

using Json = nlohmann::ordered_json;

// "points 3, 4, 5 and 2 more".
std::string some_points(const std::vector<std::size_t>& idx) {
    std::string out = idx.size() == 1 ? "point " : "points ";
    for (std::size_t k = 0; k < std::min<std::size_t>(idx.size(), 3); ++k)
        out += (k ? ", " : "") + std::to_string(idx[k]);
    if (idx.size() > 3) out += " and " + std::to_string(idx.size() - 3) + " more";
    return out;
}

// A shard file's point as the grid takes it: {"status", "message"?, "metrics"}.
Json point_result(const Json& p, const std::string& file, std::size_t k) {
    const std::string where = file + ": points[" + std::to_string(k) + "]";
    if (!p.is_object() || !p.contains("index") || !p["index"].is_number_unsigned() || !p.contains("status") ||
        !p["status"].is_string() || !p.contains("metrics") || !p["metrics"].is_object() ||
        (p.contains("message") && !p["message"].is_string()))
        throw InputError(where + ": not a point of a shard file {\"index\", \"status\", \"message\"?, \"metrics\"}");
    Json r;
    r["status"] = p["status"];
    if (p.contains("message")) r["message"] = p["message"];
    r["metrics"] = p["metrics"];
    return r;
}

}  // namespace

Json shard_json(const Study& s, const std::vector<Params>& points, const SweepRun& run, const Shard& shard) {
    std::vector<GridPoint> mine;
    for (const auto& c : shard_chains(s, shard))
        for (std::size_t i = c.begin; i < c.end; ++i)
            if (!run.results[i].is_null()) mine.push_back(grid_point(s, i, points[i], run.results[i]));
    std::sort(mine.begin(), mine.end(), [](const GridPoint& a, const GridPoint& b) { return a.index < b.index; });
    const Json grid = grid_json(s.json, mine, mine.size(), run.seconds);
    Json out;
    out["kite_version"] = grid["kite_version"];
    Json sh;
    sh["index"] = shard.index;
    sh["count"] = shard.count;
    out["shard"] = sh;
    out["study"] = grid["study"];
    Json list = Json::array();
    for (std::size_t k = 0; k < mine.size(); ++k) {
        Json p;
        p["index"] = mine[k].index;
        for (const auto& [key, v] : grid["points"][k].items()) p[key] = v;
        list.push_back(std::move(p));
    }
    out["points"] = std::move(list);
    out["summary"] = grid["summary"];
    return out;
}

SweepRun merge_shards(const Study& s, const std::vector<Params>& points, const std::vector<std::string>& files) {
    SweepRun run;
    run.results.assign(points.size(), Json());
    if (files.empty()) throw InputError("kite merge: give the shard files to merge");
    const auto all = chain_ranges(s);
    std::size_t count = 0;
    std::string count_file;
    std::map<std::size_t, std::string> shard_file;  // shard index -> the file holding it
    std::vector<std::string> point_file(points.size());
    std::vector<std::size_t> owner;
    std::vector<std::size_t> shard_of_point(points.size(), 0);

    for (const auto& file : files) {
        const Json j = parse_json_text_ordered(read_text_file(file, "shard file"), file);
        if (!j.is_object() || !j.contains("shard") || !j["shard"].is_object() || !j.contains("points") ||
            !j["points"].is_array())
            throw InputError(file + ": not a kitepower shard file (written by 'kite sweep STUDY --shard K/N')");
        if (j.value("kite_version", "") != kVersion)
            throw InputError(file + ": a shard of kite " + j.value("kite_version", "?") + ", not of this kite (" +
                             kVersion + "); merge shards written by one version");
        if (!j.contains("study") || j["study"] != s.json)
            throw InputError(file + ": a shard of a different study than " + s.source +
                             " (its \"study\" differs); merge the shards of one study");
        const Json& sh = j["shard"];
        if (!sh.contains("index") || !sh["index"].is_number_unsigned() || !sh.contains("count") ||
            !sh["count"].is_number_unsigned())
            throw InputError(file + ": shard: expected {\"index\": K, \"count\": N}");
        const Shard shard{sh["index"].get<std::size_t>(), sh["count"].get<std::size_t>()};
        if (count == 0) {
            count = shard.count;
            count_file = file;
            owner = chain_shards(all, count);
            for (std::size_t c = 0; c < all.size(); ++c)
                for (std::size_t i = all[c].begin; i < all[c].end; ++i) shard_of_point[i] = owner[c];
        } else if (shard.count != count) {
            throw InputError(file + ": shard " + shard.text() + " is one of " + std::to_string(shard.count) +
                             " shards, but " + count_file + " is one of " + std::to_string(count));
        }
        if (shard.index < 1 || shard.index > count) throw InputError(file + ": shard " + shard.text() + " is out of range");
        if (const auto it = shard_file.find(shard.index); it != shard_file.end())
            throw InputError(file + ": shard " + shard.text() + " again; " +
                             (it->second == file ? std::string("the file is given twice")
                                                 : it->second + " holds it already (a duplicated shard)"));
        shard_file[shard.index] = file;
        std::size_t expected = 0;
        for (std::size_t c = 0; c < all.size(); ++c)
            if (owner[c] == shard.index - 1) expected += all[c].size();
        const Json& list = j["points"];
        for (std::size_t k = 0; k < list.size(); ++k) {
            Json r = point_result(list[k], file, k);
            const auto i = list[k]["index"].get<std::size_t>();
            if (i >= points.size() || shard_of_point[i] != shard.index - 1)
                throw InputError(file + ": points[" + std::to_string(k) + "]: point " + std::to_string(i) +
                                 " is not in shard " + shard.text() + " of " + s.source);
            if (!run.results[i].is_null())
                throw InputError(file + ": point " + std::to_string(i) + " twice (a damaged shard file)");
            run.results[i] = std::move(r);
            point_file[i] = file;
        }
        if (list.size() != expected)
            throw InputError(file + ": shard " + shard.text() + " has " + std::to_string(list.size()) + " of its " +
                             std::to_string(expected) + " points; finish it with 'kite sweep " + s.source +
                             " --shard " + shard.text() + " --resume'");
        if (j.contains("summary") && j["summary"].contains("seconds") && j["summary"]["seconds"].is_number())
            run.seconds += j["summary"]["seconds"].get<double>();
    }
    for (std::size_t k = 1; k <= count; ++k) {
        if (shard_file.count(k)) continue;
        std::vector<std::size_t> missing;
        for (std::size_t i = 0; i < points.size(); ++i)
            if (run.results[i].is_null() && shard_of_point[i] == k - 1) missing.push_back(i);
        throw InputError("shard " + std::to_string(k) + "/" + std::to_string(count) + " is missing: no file holds it (" +
                         some_points(missing) + " of " + s.source + "); run 'kite sweep " + s.source + " --shard " +
                         std::to_string(k) + "/" + std::to_string(count) + "' and merge its file too");
    }
    run.complete = true;
    run.evaluated = points.size();
    return run;
}

SweepRun read_grid(const Study& s, const std::vector<Params>& points, const std::string& file) {
    const Json j = parse_json_text_ordered(read_text_file(file, "result grid"), file);
    if (!j.is_object() || !j.contains("points") || !j["points"].is_array() || j.contains("shard"))
        throw InputError(file + ": not a result grid (a shard file goes through 'kite merge' first)");
    if (j.value("kite_version", "") != kVersion)
        throw InputError(file + ": a grid of kite " + j.value("kite_version", "?") + ", not of this kite (" + kVersion +
                         "); sweep the study again");
    if (!j.contains("study") || j["study"] != s.json)
        throw InputError(file + ": a grid of a different study than " + s.source + " (its \"study\" differs)");
    const Json& list = j["points"];
    if (list.size() != points.size())
        throw InputError(file + ": " + std::to_string(list.size()) + " points; the study has " +
                         std::to_string(points.size()));
    SweepRun run;
    for (std::size_t k = 0; k < list.size(); ++k) {
        Json p = list[k];
        p["index"] = k;
        run.results.push_back(point_result(p, file, k));
    }
    if (j.contains("summary") && j["summary"].contains("seconds") && j["summary"]["seconds"].is_number())
        run.seconds = j["summary"]["seconds"].get<double>();
    run.complete = true;
    return run;
}

}  // namespace kite
