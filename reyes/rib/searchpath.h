// File-name resolution for RIB input: a name is looked for next to the RIB file that names it,
// then through the `Option "searchpath" "archive"|"texture"|"resource"|...` lists (RISpec 3.2
// section 4.1.4 and PRMan practice: ':'-separated directories, '&' = the previous value, '@' =
// the default, which is the current directory). Relative search directories are taken relative
// to the RIB file that set them. "resource" is also searched for every other kind. Not
// thread-safe while being set; const look-ups may run concurrently.
#pragma once

#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace tress::rib {

class SearchPaths {
  public:
    /// Sets the list for `kind` from a ':'-separated value; `base_dir` anchors relative entries.
    void set(std::string_view kind, std::string_view value, const std::string& base_dir);
    /// The directories searched for `kind` (the default "." until set).
    std::vector<std::string> list(std::string_view kind) const;
    /// The first existing regular file: `name` if absolute, else `from_dir/name`, else each
    /// search directory of `kind` (then "resource"). Empty if none exists.
    std::string resolve(const std::string& name, const std::string& from_dir,
                        std::string_view kind) const;

  private:
    std::map<std::string, std::vector<std::string>, std::less<>> m_lists;
};

}  // namespace tress::rib
