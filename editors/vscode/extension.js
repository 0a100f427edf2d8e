// Starts `metah lsp` (the metah-py language server) for .mh files.
"use strict";
const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const config = vscode.workspace.getConfiguration("metah");
  const server = {
    command: config.get("server.command", "metah"),
    args: config.get("server.args", ["lsp"]),
  };
  client = new LanguageClient(
    "metah",
    "metah-py",
    { run: server, debug: server },
    { documentSelector: [{ scheme: "file", language: "metah" }] },
  );
  context.subscriptions.push({ dispose: () => client && client.stop() });
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
