// The mnode web view's page: one HTML document with its CSS and JavaScript inline (no CDN,
// works offline). It draws the state from /state.json and then from every WebSocket message
// on /ws (the JSON of ViewJson). FinalPage embeds one state instead, for the file the mnode
// leaves when it stops (DIR/view.html).
#pragma once

#include <string>

namespace dslam::mnode {

const std::string& LivePage();
std::string FinalPage(const std::string& state_json);
// Asked for when --key-file is set and the browser has not shown the token yet.
std::string TokenPage(bool wrong_token);

}  // namespace dslam::mnode
