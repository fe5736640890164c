// Search-path lists and file-name resolution for ReadArchive, textures and resources.
#include "reyes/rib/searchpath.h"

#include <filesystem>

namespace tress::rib {

namespace fs = std::filesystem;

namespace {

const std::vector<std::string>& default_list() {
    static const std::vector<std::string> list{"."};
    return list;
}

bool is_file(const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec);
}

}  // namespace

void SearchPaths::set(std::string_view kind, std::string_view value, const std::string& base_dir) {
    const std::vector<std::string> previous = list(kind);
    std::vector<std::string> out;
    size_t start = 0;
    while (start <= value.size()) {
        size_t colon = value.find(':', start);
        if (colon == std::string_view::npos) colon = value.size();
        const std::string entry(value.substr(start, colon - start));
        start = colon + 1;
        if (entry.empty()) continue;
        if (entry == "&") {
            out.insert(out.end(), previous.begin(), previous.end());
        } else if (entry == "@") {
            out.insert(out.end(), default_list().begin(), default_list().end());
        } else if (fs::path(entry).is_absolute() || base_dir.empty()) {
            out.push_back(entry);
        } else {
            out.push_back((fs::path(base_dir) / entry).lexically_normal().string());
        }
    }
    m_lists[std::string(kind)] = std::move(out);
}

std::vector<std::string> SearchPaths::list(std::string_view kind) const {
    const auto it = m_lists.find(kind);
    return it == m_lists.end() ? default_list() : it->second;
}

std::string SearchPaths::resolve(const std::string& name, const std::string& from_dir,
                                 std::string_view kind) const {
    if (name.empty()) return {};
    const fs::path path(name);
    if (path.is_absolute()) return is_file(path) ? name : std::string();
    const fs::path beside = from_dir.empty() ? path : fs::path(from_dir) / path;
    if (is_file(beside)) return beside.lexically_normal().string();
    auto search = [&](std::string_view k) -> std::string {
        for (const std::string& dir : list(k)) {
            const fs::path candidate = fs::path(dir) / path;
            if (is_file(candidate)) return candidate.lexically_normal().string();
        }
        return {};
    };
    std::string found = search(kind);
    if (found.empty() && kind != "resource") found = search("resource");
    return found;
}

}  // namespace tress::rib
