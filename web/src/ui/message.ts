// The message area: errors (role=alert, data-testid=message) and short notices (role=status).

import { h } from "./dom";

export class Messages {
  readonly el: HTMLElement;
  private readonly errorText: HTMLElement;
  private readonly notice: HTMLElement;
  private noticeTimer: ReturnType<typeof setTimeout> | null = null;

  constructor() {
    // The alert holds the text only (tests read its textContent); the close button sits beside it.
    this.errorText = h("div", { class: "message-text", role: "alert", "data-testid": "message" });
    const close = h("button", { type: "button", class: "icon-btn", "aria-label": "Dismiss", "data-testid": "message-dismiss", onclick: () => this.clearError() }, "×");
    const error = h("div", { class: "message error", hidden: true }, this.errorText, close);
    this.notice = h("div", { class: "message notice", role: "status", "data-testid": "notice", hidden: true });
    this.el = h("div", { class: "messages" }, error, this.notice);
  }

  /** Shows one line from the server (or the page); it stays until dismissed or replaced. */
  error(text: string): void {
    const line = text.split("\n")[0].trim() || "Something went wrong.";
    this.errorText.textContent = line;
    this.errorText.parentElement!.hidden = false;
  }

  clearError(): void {
    this.errorText.textContent = "";
    this.errorText.parentElement!.hidden = true;
  }

  /** A short confirmation that fades after a few seconds. */
  info(text: string): void {
    this.notice.textContent = text;
    this.notice.hidden = false;
    if (this.noticeTimer) clearTimeout(this.noticeTimer);
    this.noticeTimer = setTimeout(() => { this.notice.hidden = true; }, 3500);
  }
}
